"""Closed-loop navigation quality of the fixed-schedule methods on a set of BARN worlds.

Runs each method the way the evaluation does: ``ADPNav-v0`` driven by the constant action of
the method's schedule (the uniform baseline = the fixed mode's initial action, the DDP
variants = the decremental mode's initial action), the standalone system around the DDP
sampler for "DDP".  Episodes run to the BARN timeout (100 s).  Prints success / collision /
timeout rates and the mean traversal time of the successful runs, per method and speed, and
optionally writes the per-episode rows as JSON.

Tune only on the train split: ``--split train`` (the default) draws the worlds from
``split_ids("train")``.

    .venv/bin/python benchmarks/nav_quality.py --methods DDP,MPPI-DDP --speeds 1.5 \
        --worlds 0:25 --seeds 0,1 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_METHODS = "DWA,DWA-DDP,MPPI,MPPI-DDP,Log-MPPI-DDP,DDP"


def run_one(job: tuple[str, float, int, int, bool]) -> dict[str, Any]:
    """run_episode, with an exception reported as the outcome "error" (the batch goes on)."""
    try:
        return run_episode(job)
    except Exception as e:  # noqa: BLE001 - reported in the table, not hidden
        name, speed, wid, seed, _ = job
        return {
            "method": name,
            "speed": speed,
            "world": wid,
            "seed": seed,
            "outcome": "error",
            "time": math.nan,
            "error": repr(e),
        }


def run_episode(job: tuple[str, float, int, int, bool]) -> dict[str, Any]:
    """One episode of method `name` at `speed` in official world `wid` with seed `seed`,
    through the evaluation's own code (adp.evaluation.episode, as ``adp eval`` runs it)."""
    name, speed, wid, seed, keep_poses = job
    from adp.evaluation.episode import make_env, policy_source
    from adp.evaluation.episode import run_episode as eval_episode
    from adp.evaluation.runner import eval_env_config
    from adp.methods import get_method
    from adp.worlds.layout import official_world_dir

    m = get_method(name)
    worlds = official_world_dir()
    if worlds is None:
        raise SystemExit("official BARN worlds not found (set ADP_BARN_DIR)")
    env = make_env(m, worlds, speed, eval_env_config(None))
    try:
        res = eval_episode(
            env, m, policy_source(m, env, None), world_dir_name="barn", world_id=wid, seed=seed
        )
        rec = res.record
        row: dict[str, Any] = {
            "method": name,
            "speed": speed,
            "world": wid,
            "seed": seed,
            "outcome": res.outcome,
            "time": rec.time_s,
            "optimal_time": rec.optimal_time_s,
            "score": rec.score,
            "wall_s": res.wall_s,
            "final_pose": [float(v) for v in res.poses[-1]],
        }
        modes = getattr(env.controller, "mode_counts", None)
        if modes is not None:
            row["modes"] = {k.value: v for k, v in modes.items()}
        if keep_poses:
            row["poses"] = res.poses.tolist()
        return row
    finally:
        env.close()


def parse_worlds(text: str, split: str) -> list[int]:
    """'a:b' = the split's worlds a..b-1 (by position); else a comma list of world ids."""
    from adp.worlds.splits import split_ids

    if ":" in text:
        a, b = text.split(":")
        return list(split_ids(split))[int(a) : int(b)]
    return [int(x) for x in text.split(",") if x]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--methods", default=DEFAULT_METHODS, help="comma list of method names")
    ap.add_argument("--speeds", default="1.5", help="comma list of max speeds (m/s)")
    ap.add_argument("--split", default="train", help="split the a:b world range refers to")
    ap.add_argument("--worlds", default="0:25", help="'a:b' positions in the split, or ids")
    ap.add_argument("--seeds", default="0", help="comma list of env seeds")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes")
    ap.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    ap.add_argument("--poses", action="store_true", help="keep each episode's poses in --out")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    speeds = [float(s) for s in args.speeds.split(",")]
    worlds = parse_worlds(args.worlds, args.split)
    seeds = [int(s) for s in args.seeds.split(",")]
    jobs = [
        (m, s, w, k, args.poses) for m in methods for s in speeds for w in worlds for k in seeds
    ]
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    print(
        f"worlds {worlds} seeds {seeds}  ({len(jobs)} episodes, {time.perf_counter() - t0:.0f} s)"
    )
    print(f"{'method':14s} {'speed':>5s} {'succ':>5s} {'coll':>5s} {'tout':>5s} {'time':>6s}")
    for m in methods:
        for s in speeds:
            rs = [r for r in rows if r["method"] == m and r["speed"] == s]
            n = len(rs)
            c = {
                k: sum(r["outcome"] == k for r in rs) / n
                for k in ("success", "collision", "timeout")
            }
            errs = [r for r in rs if r["outcome"] == "error"]
            for r in errs:
                print(f"  error {m} {s} world {r['world']} seed {r['seed']}: {r['error']}")
            ts = [r["time"] for r in rs if r["outcome"] == "success"]
            mt = float(np.mean(ts)) if ts else math.nan
            fails = [
                f"{r['world']}/{r['seed']}:{r['outcome'][0]}"
                for r in rs
                if r["outcome"] != "success"
            ]
            print(
                f"{m:14s} {s:5.1f} {c['success']:5.2f} {c['collision']:5.2f} {c['timeout']:5.2f} "
                f"{mt:6.1f}  fails {' '.join(fails)}"
            )
    if args.out is not None:
        args.out.write_text(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
