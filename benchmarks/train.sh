#!/usr/bin/env bash
# Issue 15's training runs: every ADP method on the default (barn) robot, from one config.
#
#   bash benchmarks/train.sh NAME [BUDGET]        # e.g. bash benchmarks/train.sh dwa-adp 2h
#
# runs `adp local --config configs/adp.yaml --run-dir runs/NAME` with NAME's overrides (the
# table below): the same command line `adp submit` takes to send that run to a cluster. A
# second call with the same NAME resumes the run directory (BUDGET more wall time; raise
# learner.max_updates with MAX_UPDATES=N when the run has reached it). Then
#
#   .venv/bin/python benchmarks/publish_policy.py runs/NAME NAME METHOD --source "configs/adp.yaml ..."
#
# publishes the policy, its config, budget and curves under results/policies/ (the line is
# printed at the end), and `PLANT=barn bash benchmarks/policies.sh NAME METHOD COUNTERPART`
# compares it with its DDP counterpart on the test split.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
NAME=${1:?usage: bash benchmarks/train.sh NAME [BUDGET]}
BUDGET=${2:-2h}
ADP=${ADP:-.venv/bin/adp}
# ADP-25's worlds: 25 of the 75 training worlds, numpy.random.default_rng(25).choice(train, 25,
# replace=False), sorted.
WORLDS_25="[2,24,73,85,106,114,118,119,126,134,157,162,170,178,190,192,211,234,244,264,276,279,282,292,295]"
case "$NAME" in
    adp) METHOD=ADP OVERRIDES=() ;;
    mppi-adp) METHOD=MPPI-ADP OVERRIDES=(env.planner=mppi) ;;
    dwa-adp) METHOD=DWA-ADP OVERRIDES=(env.planner=dwa) ;;
    log-mppi-adp) METHOD=Log-MPPI-ADP OVERRIDES=(env.planner=log_mppi) ;;
    adp-unc) METHOD=ADP-Unc OVERRIDES=(env.action_mode=unconstrained) ;;
    adp-inc) METHOD=ADP-Inc OVERRIDES=(env.action_mode=incremental) ;;
    adp-25) METHOD=ADP-25 OVERRIDES=("run.world_ids=$WORLDS_25") ;;
    *) echo "unknown NAME $NAME: adp mppi-adp dwa-adp log-mppi-adp adp-unc adp-inc adp-25" >&2
       exit 2 ;;
esac
OVERRIDES=(run.name="$NAME" "${OVERRIDES[@]}")
[ -z "${MAX_UPDATES:-}" ] || OVERRIDES+=(learner.max_updates="$MAX_UPDATES")
"$ADP" local --config configs/adp.yaml --run-dir "runs/$NAME" --budget "$BUDGET" "${OVERRIDES[@]}"
echo "publish: .venv/bin/python benchmarks/publish_policy.py runs/$NAME $NAME $METHOD" \
    "--source \"configs/adp.yaml ${OVERRIDES[*]}\""
