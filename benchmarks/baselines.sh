#!/usr/bin/env bash
# Issue 4's baseline numbers: the fixed-schedule methods on the official test split at 1.0, 1.5
# and 2.0 m/s, committed as results/eval/baselines.jsonl.gz, then the tables under results/tables/.
#
#   bash benchmarks/baselines.sh [RUNS] [WORKERS]      (defaults: 4 runs per world, 2 workers)
#
# Runs are added one pass at a time (pass r adds run r of every method, speed and world), so
# an interrupted evaluation still covers every method evenly; rerunning resumes where it
# stopped (adp eval skips recorded runs).  The evaluation appends to the plain working file
# results/eval/baselines.jsonl (not committed; recreated from the committed .gz when missing),
# which is compressed into the committed file once every pass is done.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
RUNS=${1:-4}
WORKERS=${2:-2}
ADP=${ADP:-.venv/bin/adp}
WORK=results/eval/baselines.jsonl
OUT=$WORK.gz
METHODS=(DDP MPPI-DDP DWA-DDP DWA MPPI Log-MPPI-DDP)
if [ ! -e "$WORK" ] && [ -e "$OUT" ]; then
    gzip -dc "$OUT" >"$WORK.tmp" && mv "$WORK.tmp" "$WORK"
fi
for r in $(seq 1 "$RUNS"); do
    for m in "${METHODS[@]}"; do
        "$ADP" eval --method "$m" --split test --max-speed 1.0,1.5,2.0 --runs "$r" \
            --workers "$WORKERS" --out "$WORK"
    done
done
gzip -9 -n -c "$WORK" >"$OUT.tmp" && mv "$OUT.tmp" "$OUT"
"$ADP" export "$OUT" --format md --out results/tables/baselines.md
"$ADP" export "$OUT" --format tex --out results/tables/baselines.tex
"$ADP" export "$OUT" --format csv --out results/tables/baselines.csv
"$ADP" export "$OUT" --table hard50 --format md --out results/tables/baselines_hard50.md
"$ADP" export "$OUT" --table hard50 --format tex --out results/tables/baselines_hard50.tex
