#!/bin/sh
# The full benchmark run behind BENCHMARKS.md (23 minutes on a 2-core EPYC, 33 on a 2 GHz Xeon; run it on an idle machine).
set -e
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
mkdir -p benchmarks/results && lscpu > benchmarks/results/lscpu.txt
$PY -m benchmarks --suite tables "$@"
$PY -m benchmarks --suite large "$@"
$PY -m benchmarks --suite policy "$@"
$PY benchmarks/load.py
$PY -m benchmarks.writeup
