#!/usr/bin/env bash
# Issue 15's tables on the default (barn) robot, from what has been evaluated so far:
#
#   bash benchmarks/tables.sh
#
# Table I (every method, all metrics) and Table II (the 50 hardest test worlds) from the
# baselines (results/eval/baselines_barn.jsonl.gz) and every trained policy's runs
# (results/eval/NAME.jsonl.gz, written by benchmarks/policies.sh); Table III (ADP-Unc / Dec /
# Inc; ADP-25 / 75; ADP's runs fill ADP-Dec and ADP-75) from the ADP variants' runs. Each in
# Markdown, LaTeX and CSV under results/tables/table{1,2,3}_barn.*. The paired differences
# against the DDP counterparts are benchmarks/policies.sh's results/eval/NAME_vs_*_barn.md;
# results/tables/table1_vs_paper.md puts Table I beside the ideal plant's and the paper's,
# table2_vs_paper.md and table3_vs_paper.md Tables II and III beside the paper's, and
# paired_barn.md every ADP method against its DDP counterpart on Table I's and II's worlds.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ADP=${ADP:-.venv/bin/adp}
OUT=results/tables
MAIN=(results/eval/baselines_barn.jsonl.gz)
ABLATION=()
for name in dwa-adp mppi-adp log-mppi-adp adp; do
    [ -f "results/eval/$name.jsonl.gz" ] && MAIN+=("results/eval/$name.jsonl.gz")
done
for name in adp adp-unc adp-inc adp-25; do
    [ -f "results/eval/$name.jsonl.gz" ] && ABLATION+=("results/eval/$name.jsonl.gz")
done
echo "Tables I and II from: ${MAIN[*]}" >&2
for fmt in md tex csv; do
    "$ADP" export "${MAIN[@]}" --plant barn --table main --out "$OUT/table1_barn.$fmt"
    "$ADP" export "${MAIN[@]}" --plant barn --table hard50 --out "$OUT/table2_barn.$fmt"
done
if [ "${#ABLATION[@]}" -gt 0 ]; then
    echo "Table III from: ${ABLATION[*]}" >&2
    for fmt in md tex csv; do
        "$ADP" export "${ABLATION[@]}" --plant barn --table ablation \
            --methods ADP-Unc,ADP-Dec,ADP-Inc,ADP-25,ADP-75 --out "$OUT/table3_barn.$fmt"
    done
fi
# Table I speed by speed beside the ideal plant's runs and the paper's (benchmarks/barn_report.py).
IDEAL=(results/eval/baselines_ideal.jsonl.gz)
for f in results/eval/ideal/*.jsonl.gz; do [ -f "$f" ] && IDEAL+=("$f"); done
.venv/bin/python benchmarks/barn_report.py --barn "${MAIN[@]}" --ideal "${IDEAL[@]}" \
    --out "$OUT/table1_vs_paper" >/dev/null
# Tables II and III beside the paper's, and every ADP method paired with its DDP counterpart on
# Table I's and Table II's worlds (benchmarks/paper_tables.py).
ALL=("${MAIN[@]}")
for f in "${ABLATION[@]}"; do [[ " ${ALL[*]} " == *" $f "* ]] || ALL+=("$f"); done
.venv/bin/python benchmarks/paper_tables.py "${ALL[@]}" --out "$OUT" >/dev/null
cat "$OUT/table1_barn.md"
