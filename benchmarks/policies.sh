#!/usr/bin/env bash
# A trained policy against its DDP counterpart on the official test split (issues 13 and 15):
#
#   bash benchmarks/policies.sh NAME METHOD COUNTERPART [RUNS] [WORKERS] [SPEEDS]
#   bash benchmarks/policies.sh adp ADP DDP 4 2 1.0,1.5,2.0
#
# evaluates results/policies/NAME.pt (with the action ranges and decision timing of its config,
# results/policies/NAME.yaml) as METHOD on the 225 test worlds, RUNS runs per world (seeds
# 0..RUNS-1, one pass at a time, resumable), into results/eval/NAME.jsonl.gz, then compares it
# world by world with COUNTERPART's runs in results/eval/baselines_PLANT.jsonl.gz (the same seeds)
# with `adp compare` (percentile bootstrap over worlds) into results/eval/NAME_vs_COUNTERPART.*
# (and on the hard50 worlds, the same runs, into NAME_vs_COUNTERPART*_hard50.md), and traces
# its choices against the clutter with `adp adaptation` (ADAPTATION=0 skips it)
#
# PLANT (default barn, the default robot) is the robot the comparison runs on, with
# baselines_PLANT; the comparison's name has _barn at the end on the barn robot. The
# ideal-plant policies of issue 13 are NAME=ideal/adp and ideal/mppi-adp (PLANT=ideal for
# their comparisons as committed, PLANT=barn for the same policies on the BARN robot).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
NAME=$1 METHOD=$2 COUNTER=$3
RUNS=${4:-2}
WORKERS=${5:-2}
SPEEDS=${6:-1.0,1.5,2.0}
ADP=${ADP:-.venv/bin/adp}
POLICY=results/policies/$NAME.pt
CONFIG=results/policies/$NAME.yaml
WORK=results/eval/$NAME.jsonl
OUT=$WORK.gz
PLANT=${PLANT:-barn}
BASE=${BASE:-results/eval/baselines_$PLANT.jsonl.gz}
SUFFIX=$([ "$PLANT" = ideal ] || echo "_$PLANT")  # the comparisons of issue 13 keep their names
if [ ! -e "$WORK" ] && [ -e "$OUT" ]; then
    gzip -dc "$OUT" >"$WORK.tmp" && mv "$WORK.tmp" "$WORK"
fi
for r in $(seq 1 "$RUNS"); do
    "$ADP" eval --method "$METHOD" --policy "$POLICY" --config "$CONFIG" --split test \
        --max-speed "$SPEEDS" --runs "$r" --workers "$WORKERS" --plant "$PLANT" --out "$WORK"
done
gzip -9 -n -c "$WORK" >"$OUT.tmp" && mv "$OUT.tmp" "$OUT"
for fmt in md json; do
    "$ADP" compare "$OUT" "$BASE" --method "$METHOD" --baseline "$COUNTER" --speeds "$SPEEDS" \
        --plant "$PLANT" --out "results/eval/${NAME}_vs_${COUNTER}$SUFFIX.$fmt"
done
# Table II's worlds: the 50 hardest test worlds, from the same runs.
"$ADP" compare "$OUT" "$BASE" --method "$METHOD" --baseline "$COUNTER" --speeds "$SPEEDS" \
    --plant "$PLANT" --split hard50 --out "results/eval/${NAME}_vs_${COUNTER}${SUFFIX}_hard50.md"
# The adaptation (issue 15): every decision of one run per test world and speed (seed 0, the
# evaluation's first run again, traced) into results/adaptation/NAME$SUFFIX.{jsonl.gz,json,png}.
if [ "${ADAPTATION:-1}" = 1 ]; then
    "$ADP" adaptation --method "$METHOD" --policy "$POLICY" --config "$CONFIG" --split test \
        --max-speed "$SPEEDS" --runs 1 --workers "$WORKERS" --plant "$PLANT" \
        --out "results/adaptation/$NAME$SUFFIX"
fi
cat "results/eval/${NAME}_vs_${COUNTER}$SUFFIX.md"
