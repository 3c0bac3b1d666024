#!/bin/sh
# The full benchmark run behind BENCHMARKS.md (23 minutes on a 2-core EPYC, 33 on a 2 GHz Xeon; run it on an idle machine).
set -e
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
mkdir -p benchmarks/results && lscpu > benchmarks/results/lscpu.txt
# `uav-route bench` writes into a fresh bench-results/ folder unless told: name the committed ones.
$PY -m benchmarks --suite tables --out benchmarks/results/tables "$@"
$PY -m benchmarks --suite large --out benchmarks/results/large "$@"
$PY -m benchmarks --suite large-short --out benchmarks/results/large_short "$@"
$PY -m benchmarks --suite policy --out benchmarks/results/policy "$@"
$PY -m benchmarks --suite wall --out benchmarks/results/wall
$PY benchmarks/load.py --out benchmarks/results/load
$PY -m benchmarks.writeup
