"""Where a trained schedule policy sits in its action box, in the runs it finished and in those
it failed:

    python pipeline/action_bounds.py [NAME ...] [--out PREFIX]

For each NAME (default: every policy with an adaptation trace) whose committed config
(``results/policies/NAME.yaml``) has a schedule action (``env.action_mode`` decremental or
incremental: T, N, p, alpha), its adaptation trace (``results/adaptation/NAME_barn.jsonl.gz``,
written by ``adp adaptation``: one line per decision, the run's outcome on each) is split by
the run's outcome, and per speed and outcome the report gives the decisions, the share of
them at the lower and at the upper bound of each action's range (within 1 % of the range's
width: the policy's tanh output saturated there), the share at the coarse corner (T at its
top, N at its bottom, p at its bottom: the fewest, longest steps, uniform from the robot on)
and the median first interval dt_1 beside DDP's (the config's initial action, which is DDP's
schedule).  A share of the decisions, not of the runs: a failed run that stalls for a minute
before its collision weighs more than one that collides at once.

Writes PREFIX.md and PREFIX.json (default results/tables/action_bounds_barn); without --out it
prints the Markdown.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from bench_io import write_result  # noqa: E402

from adp.config import load_config  # noqa: E402
from adp.fileio import atomic_write_text  # noqa: E402
from adp.planning import schedules  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ACTIONS = ("T", "N", "p", "alpha")
SCHEDULE_MODES = ("decremental", "incremental")
EDGE = 0.01
"""A decision is at a bound when within this fraction of the range's width of it."""
LAST = 20
"""The decisions before a run's end counted apart: 20 of 0.25 s, its last 5 s."""
FREE_BINS = 4
"""Free-space bins (quantiles over all of a policy's decisions) for the outcome comparison at
equal clutter: failed runs happen in clutter, where a policy may choose coarse steps anyway."""


class BoundsError(Exception):
    """A trace or config that cannot be read as this report needs; names the file."""


def _ranges(cfg: Any) -> dict[str, tuple[float, float]]:
    sch = cfg.actions.schedule
    return {a: (float(getattr(sch, a)[0]), float(getattr(sch, a)[1])) for a in ACTIONS}


def _ddp_dt_first(cfg: Any) -> float:
    init = cfg.actions.schedule.initial
    return float(schedules.ddp(float(init.T), int(init.N), float(init.p))[0])


def _decisions(path: Path) -> list[dict[str, Any]]:
    """The trace's decisions (adp.evaluation.adaptation.read_rows) as the fields used here."""
    from adp.errors import AdpError
    from adp.evaluation.adaptation import read_rows

    try:
        rows = read_rows(path)
    except (OSError, AdpError) as exc:
        raise BoundsError(f"{path}: cannot read the adaptation trace: {exc}") from None
    out = []
    for i, r in enumerate(rows):
        d = r.decision
        if len(d.params) != len(ACTIONS):
            raise BoundsError(
                f"{path}, line {i + 1}: params {list(d.params)!r} is not the four schedule "
                f"actions {', '.join(ACTIONS)}"
            )
        out.append({
            "world_id": r.world_id, "max_speed": r.max_speed, "seed": r.seed,
            "outcome": r.outcome, "step": d.step, "free": d.free, "params": list(d.params),
            "dt_first": d.dt_first,
        })  # fmt: skip
    return out


def summary(rows: list[dict[str, Any]], ranges: dict[str, tuple[float, float]]) -> dict[str, Any]:
    """Shares at each bound, at the coarse corner, and the median dt_1 of these decisions."""
    n = len(rows)
    at: dict[str, dict[str, float]] = {}
    flags = []
    for r in rows:
        f = {}
        for a, x in zip(ACTIONS, r["params"], strict=True):
            lo, hi = ranges[a]
            tol = EDGE * (hi - lo)
            f[a] = "low" if x <= lo + tol else "high" if x >= hi - tol else "inside"
        flags.append(f)
    for a in ACTIONS:
        at[a] = {
            side: sum(f[a] == side for f in flags) / n if n else float("nan")
            for side in ("low", "high")
        }
    corner = [f["T"] == "high" and f["N"] == "low" and f["p"] == "low" for f in flags]
    runs: dict[tuple[Any, ...], list[int]] = {}
    for i, r in enumerate(rows):
        runs.setdefault(_run(r), []).append(i)
    last = [i for idx in runs.values() for i in sorted(idx, key=lambda i: rows[i]["step"])[-LAST:]]
    return {
        "decisions": n,
        "runs": len(runs),
        "at_bound": at,
        "coarse_corner": sum(corner) / n if n else float("nan"),
        "coarse_corner_last": sum(corner[i] for i in last) / len(last) if last else float("nan"),
        "dt_first_median": statistics.median(r["dt_first"] for r in rows) if n else float("nan"),
    }


def _run(r: dict[str, Any]) -> tuple[Any, ...]:
    return (r["world_id"], float(r["max_speed"]), r["seed"])


def by_free_space(
    rows: list[dict[str, Any]], ranges: dict[str, tuple[float, float]]
) -> list[dict[str, Any]]:
    """The finished and the failed runs' decisions compared within free-space bins (FREE_BINS
    quantile bins over all the decisions, every speed together)."""
    free = sorted(float(r["free"]) for r in rows)
    if not free:
        return []
    edges = [free[min(len(free) - 1, (k * len(free)) // FREE_BINS)] for k in range(FREE_BINS)]
    edges.append(free[-1])
    out = []
    for k in range(FREE_BINS):
        lo, hi = edges[k], edges[k + 1]
        last_bin = k == FREE_BINS - 1
        mine = [r for r in rows if lo <= float(r["free"]) and (float(r["free"]) < hi or last_bin)]
        out.append({
            "free_lo": lo,
            "free_hi": hi,
            "success": summary([r for r in mine if r["outcome"] == "success"], ranges),
            "failure": summary([r for r in mine if r["outcome"] != "success"], ranges),
        })  # fmt: skip
    return out


def report(name: str, root: Path = ROOT) -> dict[str, Any] | None:
    """The report of one policy, or None when its action is not a schedule."""
    yaml = root / "results/policies" / f"{name}.yaml"
    trace = root / "results/adaptation" / f"{name}_barn.jsonl.gz"
    cfg = load_config(yaml)
    if cfg.env.action_mode not in SCHEDULE_MODES:
        return None
    if not trace.is_file():
        raise BoundsError(f"{trace}: no adaptation trace of {name} (adp adaptation writes it)")
    ranges = _ranges(cfg)
    rows = _decisions(trace)
    by_speed: dict[str, dict[str, Any]] = {}
    for speed in sorted({float(r["max_speed"]) for r in rows}):
        mine = [r for r in rows if float(r["max_speed"]) == speed]
        by_speed[f"{speed:g}"] = {
            "success": summary([r for r in mine if r["outcome"] == "success"], ranges),
            "failure": summary([r for r in mine if r["outcome"] != "success"], ranges),
        }
    return {
        "name": name,
        "trace": str(trace.relative_to(root)),
        "config": str(yaml.relative_to(root)),
        "mode": cfg.env.action_mode,
        "ranges": {a: list(v) for a, v in ranges.items()},
        "ddp_dt_first": _ddp_dt_first(cfg),
        "by_speed": by_speed,
        "by_free_space": by_free_space(rows, ranges),
    }


def _pct(x: float) -> str:
    return "-" if x != x else f"{100 * x:.0f} %"


def markdown(reports: list[dict[str, Any]]) -> str:
    lines = [
        "**Where each schedule policy's actions sit in their ranges**, in the decisions of the runs "
        "it finished and of those it failed (its adaptation trace: one run per test world and "
        f"speed). At a bound: within {100 * EDGE:g} % of the range's width of it. Coarse corner: T "
        "at its top, N and p at their bottoms together (the fewest, longest steps, uniform from "
        "the robot on). dt_1: the first integration interval, median, against DDP's.",
        "",
        "| policy | m/s | runs | decisions | runs' outcome | T at top | N at bottom | N at top "
        "| p at bottom | alpha at bottom | coarse corner | coarse corner, last 5 s "
        "| dt_1 median (s) | DDP's dt_1 (s) |",
        "|:--|--:|--:|--:|:--|--:|--:|--:|--:|--:|--:|--:|--:|--:|",
    ]
    for rep in reports:
        for speed, outcomes in rep["by_speed"].items():
            for outcome, s in outcomes.items():
                if not s["decisions"]:
                    continue
                b = s["at_bound"]
                lines.append(
                    "| "
                    + " | ".join(
                        [
                            rep["name"],
                            speed,
                            str(s["runs"]),
                            str(s["decisions"]),
                            outcome,
                            _pct(b["T"]["high"]),
                            _pct(b["N"]["low"]),
                            _pct(b["N"]["high"]),
                            _pct(b["p"]["low"]),
                            _pct(b["alpha"]["low"]),
                            _pct(s["coarse_corner"]),
                            _pct(s["coarse_corner_last"]),
                            f"{s['dt_first_median']:.3f}",
                            f"{rep['ddp_dt_first']:.4f}",
                        ]
                    )
                    + " |"
                )
    lines += [
        "",
        "**The coarse corner at equal clutter**: the same decisions in free-space bins (quantiles "
        "over each policy's decisions, every speed together), the finished runs' against the "
        "failed runs'.",
        "",
        "| policy | free space | decisions finished / failed | coarse corner, finished "
        "| coarse corner, failed |",
        "|:--|:--|--:|--:|--:|",
    ]
    for rep in reports:
        for b in rep["by_free_space"]:
            ok, bad = b["success"], b["failure"]
            lines.append(
                f"| {rep['name']} | {b['free_lo']:.2f}-{b['free_hi']:.2f} "
                f"| {ok['decisions']} / {bad['decisions']} | {_pct(ok['coarse_corner'])} "
                f"| {_pct(bad['coarse_corner'])} |"
            )
    lines.append("")
    lines.append(
        "Ranges and DDP's schedule from each policy's config (results/policies/NAME.yaml); "
        "decisions from results/adaptation/NAME_barn.jsonl.gz (pipeline/action_bounds.py)."
    )
    lines.append("")
    return "\n".join(lines)


def default_names(root: Path = ROOT) -> list[str]:
    found = sorted((root / "results/adaptation").glob("*_barn.jsonl.gz"))
    names = [f.name.removesuffix("_barn.jsonl.gz") for f in found]
    return [n for n in names if (root / "results/policies" / f"{n}.yaml").is_file()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="policy names (default: every traced policy)")
    ap.add_argument("--out", type=Path, default=None, help="write PREFIX.md and PREFIX.json")
    args = ap.parse_args(argv)
    names = args.names or default_names()
    reports = []
    try:
        for name in names:
            rep = report(name)
            if rep is not None:
                reports.append(rep)
    except (BoundsError, OSError) as exc:
        print(f"action_bounds.py: {exc}", file=sys.stderr)
        return 2
    text = markdown(reports)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(Path(f"{args.out}.md"), text)
    write_result(Path(f"{args.out}.json"), {"benchmark": "action_bounds", "policies": reports})
    return 0


if __name__ == "__main__":
    sys.exit(main())
