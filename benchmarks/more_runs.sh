#!/usr/bin/env bash
# Issue 15's evaluation raised to more runs per world (the paper's protocol has 20), on the
# default (barn) robot, pass by pass:
#
#   bash benchmarks/more_runs.sh RUNS [WORKERS]     # e.g. bash benchmarks/more_runs.sh 8
#
# For r = 1..RUNS: pass r of the baselines (benchmarks/baselines.sh with FIRST_PASS=r: run r
# of every fixed-schedule method, speed and test world), then pass r of every published ADP
# method of benchmarks/adp_methods.sh (results/policies/NAME.pt; benchmarks/policies.sh with
# FIRST_PASS=r and ADAPTATION=0: the adaptation is traced from the first run's seed, which more
# runs leave as it is), each method's committed file packed after its pass. A stop (a
# session's end) leaves every method within one run per world of the others; rerunning goes
# on where it stopped, since recorded runs are skipped. Then benchmarks/tables.sh and the
# README's included copies (scripts/readme_tables.py). The README's hand-written figures quote
# the runs they were written from: read them again against the new tables.
set -euo pipefail

main() {
    cd "$(dirname "${BASH_SOURCE[0]}")/.."
    local usage="usage: bash benchmarks/more_runs.sh RUNS [WORKERS]"
    local runs=${1:?$usage} workers=${2:-2} r name
    if ! [[ "$runs" =~ ^[1-9][0-9]*$ ]]; then
        echo "more_runs.sh: RUNS must be a positive whole number, got '$runs' ($usage)" >&2
        return 2
    fi
    source benchmarks/adp_methods.sh
    local published=()
    for name in $ADP_METHOD_NAMES; do
        [ -f "results/policies/$name.pt" ] && published+=("$name")
    done
    log() { printf '[more_runs] %s (%s)\n' "$*" "$(date -u +%H:%M:%S)" >&2; }
    log "$runs runs per world: the baselines and ${published[*]:-no published policy}"
    for r in $(seq 1 "$runs"); do
        log "pass $r: baselines"
        FIRST_PASS=$r bash benchmarks/baselines.sh "$r" "$workers" barn
        for name in "${published[@]}"; do
            adp_method "$name"
            log "pass $r: $METHOD against $COUNTER"
            FIRST_PASS=$r PLANT=barn BASE=results/eval/baselines_barn.jsonl.gz ADAPTATION=0 \
                bash benchmarks/policies.sh "$name" "$METHOD" "$COUNTER" "$r" "$workers"
        done
    done
    log "tables"
    bash benchmarks/tables.sh >/dev/null
    .venv/bin/python scripts/readme_tables.py
    log "done"
}

# The body is a function, called and followed by exit on one line that bash reads whole
# before it runs: an edit of this file while it runs (hours) does not change what runs.
main "$@"; exit
