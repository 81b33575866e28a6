#!/usr/bin/env bash
# Issue 4's baseline numbers: the fixed-schedule methods on the official test split at 1.0, 1.5
# and 2.0 m/s, appended to results/eval/baselines.jsonl, then the tables under results/tables/.
#
#   bash benchmarks/baselines.sh [RUNS] [WORKERS]      (defaults: 4 runs per world, 2 workers)
#
# Runs are added one pass at a time (pass r adds run r of every method, speed and world), so
# an interrupted evaluation still covers every method evenly; rerunning resumes where it
# stopped (adp eval skips recorded runs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
RUNS=${1:-4}
WORKERS=${2:-2}
ADP=${ADP:-.venv/bin/adp}
OUT=results/eval/baselines.jsonl
METHODS=(DDP MPPI-DDP DWA-DDP DWA MPPI Log-MPPI-DDP)
for r in $(seq 1 "$RUNS"); do
    for m in "${METHODS[@]}"; do
        "$ADP" eval --method "$m" --split test --max-speed 1.0,1.5,2.0 --runs "$r" \
            --workers "$WORKERS" --out "$OUT"
    done
done
"$ADP" export "$OUT" --format md --out results/tables/baselines.md
"$ADP" export "$OUT" --format tex --out results/tables/baselines.tex
"$ADP" export "$OUT" --format csv --out results/tables/baselines.csv
"$ADP" export "$OUT" --table hard50 --format md --out results/tables/baselines_hard50.md
"$ADP" export "$OUT" --table hard50 --format tex --out results/tables/baselines_hard50.tex
