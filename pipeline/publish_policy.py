"""Publish a trained run's policy under ``results/policies/``, the same way for every
method:

    .venv/bin/python pipeline/publish_policy.py RUN NAME METHOD --source configs/NAME.yaml

writes

- ``NAME.pt``: the run's latest published checkpoint;
- ``NAME.yaml``: the run's resolved config (``RUN/config.yaml``);
- ``NAME.json``: the training budget, counted from ``RUN/metrics/learner.jsonl``: transitions,
  updates, episodes, wall time (the learner's metrics lines from first to last, leaving out the
  gaps of more than ``--gap`` seconds between sessions of a resumed run, which are counted as
  sessions), cores, actors, learner threads and device, and the config changes of its resumed
  sessions (``RUN/config-history.jsonl``: learner threads, budget) with the update count at
  which each took effect;
- ``NAME_curves.png`` / ``NAME_curves.json`` and ``NAME_heldout.jsonl.gz``: ``adp curves``
  with every archived checkpoint evaluated noise-free on 12 fixed training worlds
  (``HELDOUT_IDS``, spread over the split's difficulty order) at 1.5 and 2.0 m/s (resumable:
  a second call evaluates only the new checkpoints).

``--skip-curves`` publishes the policy and its budget only.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from workcopy import check_copy, open_copy, pack

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))  # bench_io: the one writer of result JSONs
OUT = ROOT / "results" / "policies"
EVAL = ROOT / "results" / "eval"
"""Where pipeline/policies.sh puts each published policy's test runs (NAME.jsonl.gz)."""
HELDOUT_IDS = "2,85,113,126,157,162,190,199,210,213,294,295"
"""The fixed training worlds of every policy's checkpoint panel (docs/training.md, "Trained policies")."""
HELDOUT_SPEEDS = "1.5,2.0"


def budget(run: Path, gap: float, version: int | None = None) -> dict:
    """Transitions, updates, episodes and wall time of a run up to the checkpoint `version`
    (default: the last one logged), from its learner's metrics."""
    lines = (run / "metrics" / "learner.jsonl").read_text().splitlines()
    rows = []
    for n, text in enumerate(lines, 1):
        try:
            rows.append(json.loads(text))
        except json.JSONDecodeError:
            if n < len(lines):  # only a torn last line may be unreadable
                raise SystemExit(f"{run}/metrics/learner.jsonl:{n}: not JSON") from None
    ends = [
        i
        for i, r in enumerate(rows)
        if r.get("kind") == "checkpoint" and (version is None or r.get("version") == version)
    ]
    if not ends:
        which = "no checkpoint" if version is None else f"no checkpoint {version}"
        raise SystemExit(f"{run}: {which} in metrics/learner.jsonl")
    rows = rows[: ends[-1] + 1]  # what had happened when that checkpoint was published
    last = rows[-1]
    times = [float(r["t"]) for r in rows if "t" in r]
    wall, sessions = 0.0, 1
    for a, b in zip(times, times[1:], strict=False):
        if b - a > gap:
            sessions += 1
        else:
            wall += max(0.0, b - a)
    return {
        "checkpoint_version": int(last["version"]),
        "transitions": int(last["transitions_seen"]),
        "updates": int(last["updates"]),
        "episodes": sum(r.get("kind") == "episode" for r in rows),
        "wall_s": round(wall),
        "sessions": sessions,
    }


def config_changes(run: Path) -> list[dict[str, Any]]:
    """The run's resumable config changes (``RUN/config-history.jsonl``), each with the
    learner's update count when it took effect (its first metrics line after the change).

    A torn last line is a change that never reached config.yaml and is left out."""
    path = run / "config-history.jsonl"
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    rows = []
    for n, text in enumerate(lines, 1):
        try:
            rows.append(json.loads(text))
        except json.JSONDecodeError:
            if n < len(lines):
                raise SystemExit(f"{path}:{n}: not JSON") from None
    metrics = []
    for text in (run / "metrics" / "learner.jsonl").read_text().splitlines():
        try:
            m = json.loads(text)
        except json.JSONDecodeError:
            continue  # budget() has checked the file; only its torn last line is skipped
        if "t" in m and "updates" in m:
            metrics.append((float(m["t"]), int(m["updates"])))
    out = []
    for r in rows:
        after = next((u for t, u in metrics if t >= float(r["unix"])), None)
        out.append({
            "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(float(r["unix"]))),
            "at_updates": after,
            "changes": list(r["changes"]),
        })  # fmt: skip
    return out


def _in_repo(path: Path) -> str:
    """`path` relative to the repository when it is inside it, else absolute."""
    full = path.resolve()
    try:
        return str(full.relative_to(ROOT.resolve()))
    except ValueError:
        return str(full)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="the run directory (adp local --run-dir)")
    ap.add_argument("name", help="file name under results/policies, e.g. adp")
    ap.add_argument("method", help="the method it is, e.g. ADP, MPPI-ADP, ADP-Inc")
    ap.add_argument("--source", required=True, help="the config the run was started from")
    ap.add_argument("--note", default="", help="what the numbers do not say (sessions, sharing)")
    ap.add_argument("--gap", type=float, default=120.0, help="seconds that separate sessions")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-curves", action="store_true")
    ap.add_argument("--adp", default=str(ROOT / ".venv" / "bin" / "adp"))
    args = ap.parse_args(argv)
    run: Path = args.run
    latest = json.loads((run / "checkpoints" / "latest.json").read_text())
    name = args.name
    # Everything is read and checked before anything is written: a failure leaves the
    # published files as they were.
    from adp.checkpoints import load_policy
    from adp.config import load_config

    checkpoint = run / "checkpoints" / latest["file"]
    meta = load_policy(checkpoint)[1]
    version = meta.version
    _check_evaluated(name, args.method, meta)
    spent = budget(run, args.gap, version)
    cfg = load_config(run / "config.yaml")
    device = _learner_device(run)
    from adp.worlds.training import describe

    worlds = describe(cfg.run) + _generation_note(cfg.run.extra_worlds)
    info = {
        "policy": f"results/policies/{name}.pt",
        "method": args.method,
        "plant": cfg.env.plant,
        "action_mode": cfg.env.action_mode,
        "config": f"results/policies/{name}.yaml (the run's resolved config; source {args.source})",
        **spent,
        "wall_note": args.note,
        "cores": os.cpu_count(),
        "cores_note": "of the machine that published it (the one that trained it here)",
        "actors": cfg.local.actors,
        "learner_threads": cfg.learner.threads,
        "config_changes": config_changes(run),
        "learner_device": device,
        "training_worlds": f"{worlds}, max speeds "
        + ", ".join(f"{s:.1f}" for s in cfg.actors.max_speeds)
        + " m/s in turn",
        "curves": f"results/policies/{name}_curves.png (numbers in {name}_curves.json; archived "
        f"checkpoints on {panel_worlds(cfg.run.world_ids)}, noise-free, in "
        f"{name}_heldout.jsonl.gz)",
    }
    heldout = OUT / f"{name}_heldout.jsonl"
    packed = OUT / f"{name}_heldout.jsonl.gz"
    if not args.skip_curves:
        _check_heldout(packed, heldout, run)
        check_copy(packed, heldout)
    from bench_io import write_result

    from adp.fileio import atomic_write_bytes

    OUT.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(OUT / f"{name}.pt", checkpoint.read_bytes())
    atomic_write_bytes(OUT / f"{name}.yaml", (run / "config.yaml").read_bytes())
    write_result(
        OUT / f"{name}.json",
        info,
        indent=2,
        argv=sys.argv if argv is None else ["pipeline/publish_policy.py", *argv],
    )
    print(json.dumps(info, indent=2))
    if args.skip_curves:
        return 0
    open_copy(packed, heldout)  # go on from the committed evaluations
    # run from the repository, naming its files from there: the curves' JSON records the run
    # and the held-out file as given, and a committed one should not name this machine's paths
    cmd = [
        args.adp, "curves", _in_repo(run), "--eval-archive", "--method", args.method,
        "--ids", HELDOUT_IDS, "--speeds", HELDOUT_SPEEDS, "--runs", "1",
        "--workers", str(args.workers), "--heldout", _in_repo(heldout),
        "--out", _in_repo(OUT / f"{name}_curves.png"),
    ]  # fmt: skip
    print(" ".join(cmd), file=sys.stderr)
    subprocess.run(cmd, check=True, cwd=ROOT)
    pack(heldout, packed)
    return 0


def _generation_note(extra: str) -> str:
    """How run.extra_worlds was made, from the generation.json `adp worlds generate` leaves
    beside its worlds ("" without extra worlds or that file)."""
    if not extra:
        return ""
    try:
        made = json.loads((Path(extra) / "generation.json").read_text())
    except (OSError, ValueError):
        return " (how they were made is not recorded)"
    kept = made.get("kept")
    return (
        f" (made by `{made.get('command', '?')}`: {kept} of {made.get('drawn')} drawn "
        f"BARN-recipe worlds kept, those with {made.get('filter', '?')})"
    )


def panel_worlds(world_ids: tuple[int, ...] | list[int] | None) -> str:
    """What the checkpoint panel's worlds are to a run trained on `world_ids` (None: the
    whole train split, which holds all of them)."""
    ids = [int(i) for i in HELDOUT_IDS.split(",")]
    if not world_ids:
        return f"{len(ids)} fixed training worlds"
    mine = sum(i in set(world_ids) for i in ids)
    return (
        f"{len(ids)} fixed worlds of the train split, {mine} of them among this run's "
        f"{len(world_ids)} training worlds"
    )


def _learner_device(run: Path) -> str:
    """The device the learner said it used (its log's "device ..." line), else "unknown"."""
    log = run / "logs" / "learner.log"
    found = "unknown"
    if log.is_file():
        for line in log.read_text().splitlines():
            words = line.split()
            if len(words) > 2 and words[1] == "device":
                found = words[2]
    return found


def _check_evaluated(name: str, method: str, meta: Any) -> None:
    """The test runs already under results/eval/NAME.* must be of the checkpoint about to be
    published as NAME.pt (the same version, and publication time where recorded): a new
    policy published over evaluated results would stand beside numbers that are not its own
    (pipeline/policies.sh and adp eval would refuse to go on, but only after NAME.pt had
    been replaced)."""
    from adp.evaluation.protocol import not_of_policy
    from adp.evaluation.results_file import read_records

    base = EVAL / name
    for path in (Path(f"{base}.jsonl"), Path(f"{base}.jsonl.gz")):
        if not path.exists():
            continue
        runs = [r for r in read_records(path) if r.method == method and r.label is None]
        if not_of_policy(runs, meta.version, meta.created_unix):
            versions = ", ".join(sorted({str(r.policy_version) for r in runs}))
            raise SystemExit(
                f"{path} holds the test runs of {method} version {versions}, and the checkpoint "
                f"to publish as results/policies/{name}.pt is version {meta.version} "
                f"(published at unix time {meta.created_unix:.3f}): move "
                f"results/eval/{name}.jsonl.gz, results/eval/{name}.jsonl and "
                f"results/eval/{name}_vs_* away first, so that the new policy is evaluated from "
                "scratch"
            )


def _check_heldout(packed: Path, heldout: Path, run: Path) -> None:
    """Held-out runs already published under this name must be of this run's checkpoints:
    the curves average them by version, so another run's would mix in.  Another run's are
    told by their path, or, for a run trained again from scratch in the same directory, by
    their checkpoints' publication time (``adp eval`` refuses those); lines written before
    that time was recorded cannot be told apart, so they are refused too."""
    from adp.evaluation.results_file import read_records

    mine = run.resolve()
    for path in (heldout, packed):
        if not path.exists():
            continue
        records = read_records(path)
        # adp curves runs in the repository (main), so a relative policy path is from there
        other = {
            r.policy_path
            for r in records
            if r.policy_path is not None
            and not (ROOT / r.policy_path).resolve().is_relative_to(mine)
        }
        if other:
            raise SystemExit(
                f"{path}: held-out runs of another run's checkpoints ({sorted(other)[0]}, ...); "
                "move the file away to publish this run under the same name"
            )
        undated = [
            r for r in records if r.policy_path is not None and r.policy_created_unix is None
        ]
        if undated:
            raise SystemExit(
                f"{path}: {len(undated)} held-out runs (the first of checkpoint "
                f"v{undated[0].policy_version}) carry no publication time, so they cannot be "
                f"told from runs of {run}'s own checkpoints of the same versions; move {packed} "
                f"and {heldout} away to evaluate this run's checkpoints from scratch"
            )


if __name__ == "__main__":
    sys.exit(main())
