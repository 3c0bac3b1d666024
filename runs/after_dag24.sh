#!/bin/bash
# session 24's rule (select_session24.md): A = mean of every counted epoch (>= 20 steps) of the run,
# B = mean of the later half; 1.12's score must come back as 4.788 (the sets are seeded and the
# decoding deterministic)
set -euo pipefail
cd /work/main
PY=.venv/bin/python
mapfile -t COUNTED < <($PY - <<'P'
import csv
prev = 29302
for row in csv.DictReader(open("runs/dag24/log.csv")):
    step = int(row["step"])
    if step - prev >= 20:
        print(f"runs/dag24/epoch{row['epoch']}.pt")
    prev = step
P
)
K=${#COUNTED[@]}
echo "counted epochs: $K"
$PY -m model_export.average "${COUNTED[@]}" --out runs/dag24/A.pt --threads 1
CANDS=(runs/dag24/A.pt)
if [ "$K" -ge 2 ]; then
    echo "B: ${COUNTED[*]:K-K/2}"
    $PY -m model_export.average "${COUNTED[@]:K-K/2}" --out runs/dag24/B.pt --threads 1
    CANDS+=(runs/dag24/B.pt)
fi
date -u
.venv/bin/uav-route select --per-cell 8 --threads 1 checkpoints/policy/trainer_state.pt "${CANDS[@]}"
date -u
