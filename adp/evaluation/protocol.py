"""The paper's aggregation protocol: from run records to one number per method, speed and metric.

Per world (for one method at one max speed) the runs are ranked by score; with n runs the
``n // 4`` best and ``n // 4`` worst are dropped (the paper's 20 runs: 5 and 5) and the rest
are averaged, a failed run counting :data:`FAILED_RUN_TIME_S` in the time.  The world means
are then averaged over worlds, every world weighing the same.  (REFERENCE "BARN benchmark",
paper Sec. IV "Evaluation Metrics".)
"""

from __future__ import annotations

import warnings
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from adp.evaluation.records import ResultsError, ResultsWarning, RunKey, RunRecord

FAILED_RUN_TIME_S = 50.0
"""Time a failed run (collision or timeout) counts in the average time."""

WorldKey = tuple[str, int]
"""(world_dir, world_id)."""

CellKey = tuple[str, float]
"""(row, max_speed): the row is the method, or the runs' label (``RunRecord.row``); the speed
as :func:`speed_key` groups it."""


def speed_key(speed: float) -> float:
    """A max speed as the tables group it: speeds come from JSON and from the command line,
    and rounding makes 1.5 and 1.5000000001 one speed."""
    return round(float(speed), 6)


@dataclass(frozen=True)
class Metrics:
    """Means over runs (or over worlds); rates are fractions in [0, 1]."""

    success: float
    time_s: float
    score: float
    collision: float
    timeout: float


@dataclass(frozen=True)
class WorldSummary:
    """One world, one method, one speed: the trimmed means."""

    world: WorldKey
    n_runs: int
    n_kept: int
    metrics: Metrics


@dataclass(frozen=True)
class CellSummary:
    """One method (or labelled row) at one speed, averaged over its worlds."""

    method: str
    """The row's name: the method, or the label of its runs (``RunRecord.row``)."""
    max_speed: float
    worlds: tuple[WorldSummary, ...]
    metrics: Metrics

    @property
    def n_worlds(self) -> int:
        return len(self.worlds)

    @property
    def runs_per_world(self) -> tuple[int, int]:
        """(fewest, most) runs in one world."""
        counts = [w.n_runs for w in self.worlds]
        return min(counts), max(counts)

    @property
    def world_keys(self) -> frozenset[WorldKey]:
        return frozenset(w.world for w in self.worlds)


def trim_count(n_runs: int) -> int:
    """How many runs are dropped from EACH end of a world's ranking: ``n_runs // 4``."""
    if n_runs < 0:
        raise ValueError(f"trim_count: n_runs must be >= 0, got {n_runs}")
    return n_runs // 4


def trim_note(runs_per_world: Iterable[int]) -> str:
    """How many runs per world the cells have and what the protocol dropped, in words, e.g.
    "4 runs per world, the 1 best and 1 worst dropped" (the benchmarks' notes under tables
    beside the paper's).  ValueError for no counts."""
    counts = sorted(set(runs_per_world))
    if not counts:
        raise ValueError("trim_note: no runs per world given")
    if len(counts) == 1:
        n, k = counts[0], trim_count(counts[0])
        runs = f"{n} run{'s' if n != 1 else ''} per world"
        return f"{runs}, none dropped" if k == 0 else f"{runs}, the {k} best and {k} worst dropped"
    trims = ", ".join(f"{trim_count(n)} of {n}" for n in counts)
    return (
        f"{counts[0]}-{counts[-1]} runs per world (uneven across worlds or methods), the best "
        f"and worst n/4 dropped at each end ({trims})"
    )


def effective_time(record: RunRecord) -> float:
    """The run's time as averaged: its traversal time if it succeeded, else 50 s."""
    return record.time_s if record.success else FAILED_RUN_TIME_S


def _rank_key(r: RunRecord) -> tuple[float, float, int]:
    # Worst first: lower score, then (equal scores, e.g. successes faster than 2*OT) the
    # longer time.  The seed only makes the order of true ties (say a collision and a
    # timeout, both score 0 and 50 s) deterministic.
    return (r.score, -effective_time(r), r.seed)


def kept_runs(runs: Sequence[RunRecord]) -> list[RunRecord]:
    """The runs that survive trimming, worst first."""
    k = trim_count(len(runs))
    ranked = sorted(runs, key=_rank_key)
    return ranked[k : len(ranked) - k]


def _mean_metrics(items: Sequence[Metrics]) -> Metrics:
    n = len(items)
    return Metrics(
        success=sum(m.success for m in items) / n,
        time_s=sum(m.time_s for m in items) / n,
        score=sum(m.score for m in items) / n,
        collision=sum(m.collision for m in items) / n,
        timeout=sum(m.timeout for m in items) / n,
    )


def summarize_world(runs: Sequence[RunRecord]) -> WorldSummary:
    """Trimmed means of the runs of one world (one method or labelled row, one speed)."""
    if not runs:
        raise ValueError("summarize_world: no runs")
    first = runs[0]
    cells = {(r.row, speed_key(r.max_speed), r.world_dir, r.world_id) for r in runs}
    if len(cells) != 1:
        raise ValueError(
            f"summarize_world: runs of several method/speed/world cells: {sorted(cells)}"
        )
    kept = kept_runs(runs)
    per_run = [
        Metrics(
            success=float(r.success),
            time_s=effective_time(r),
            score=r.score,
            collision=float(r.collision),
            timeout=float(r.timeout),
        )
        for r in kept
    ]
    return WorldSummary(
        world=(first.world_dir, first.world_id),
        n_runs=len(runs),
        n_kept=len(kept),
        metrics=_mean_metrics(per_run),
    )


def drop_duplicates(records: Iterable[RunRecord]) -> list[RunRecord]:
    """The records with each run key once (the first one kept); warns about the others.

    Duplicates appear when two runners wrote the same run, or a file was given twice; counting
    them would weigh those runs twice.
    """
    seen: set[RunKey] = set()
    out: list[RunRecord] = []
    dropped: Counter[str] = Counter()
    for r in records:
        key = r.key()
        if key in seen:
            dropped[r.method] += 1
            continue
        seen.add(key)
        out.append(r)
    if dropped:
        detail = ", ".join(f"{m}: {n}" for m, n in sorted(dropped.items()))
        warnings.warn(
            f"ignored {sum(dropped.values())} duplicate runs (same method, world, speed, seed, "
            f"policy and label; the first one is kept) -- {detail}",
            ResultsWarning,
            stacklevel=2,
        )
    return out


def policy_mix(records: Iterable[RunRecord]) -> str | None:
    """None if `records` come from one policy, else a description of the policies they mix.

    One policy: one checkpoint version and at most one publication time among the records
    that carry it (``policy_created_unix``; older lines have none).  The path is not part of
    it: a checkpoint, its archived copy and its published copy under ``results/policies/``
    are one policy, while a live run evaluated through its run directory names another file
    at every version."""
    records = list(records)
    versions = Counter(r.policy_version for r in records)
    created = Counter(r.policy_created_unix for r in records if r.policy_created_unix is not None)
    if len(versions) > 1:
        paths: dict[int | None, set[str | None]] = defaultdict(set)
        for r in records:
            paths[r.policy_version].add(r.policy_path)
        return "; ".join(
            f"version {v} ({', '.join(sorted(map(str, paths[v])))}): {n} runs"
            for v, n in sorted(versions.items(), key=lambda kv: -1 if kv[0] is None else kv[0])
        )
    if len(created) > 1:
        (v,) = versions
        return "; ".join(
            f"version {v} published at unix time {c:.3f}: {n} runs"
            for c, n in sorted(created.items())
        )
    return None


def not_of_policy(
    records: Iterable[RunRecord], version: int | None, created_unix: float | None
) -> list[RunRecord]:
    """The records that are not runs of the checkpoint with this version and publication
    time (the identity of :func:`policy_mix`: another version, or a publication time that
    both sides know and that differs)."""
    return [
        r
        for r in records
        if r.policy_version != version
        or (
            r.policy_created_unix is not None
            and created_unix is not None
            and r.policy_created_unix != created_unix
        )
    ]


def check_one_policy_per_row(records: Iterable[RunRecord]) -> None:
    """ResultsError if a row's runs come from more than one policy (:func:`policy_mix`): a
    table or a comparison would average different models in one row.  ``adp eval`` refuses
    to write such a file; this catches files put together by hand."""
    rows: dict[str, list[RunRecord]] = defaultdict(list)
    for r in records:
        rows[r.row].append(r)
    for row, runs in sorted(rows.items()):
        mix = policy_mix(runs)
        if mix is not None:
            raise ResultsError(
                f"row {row!r} mixes runs of several policies ({mix}): keep one policy's runs "
                "per row (or tell them apart with adp eval --label)"
            )


def summarize(records: Iterable[RunRecord]) -> dict[CellKey, CellSummary]:
    """Per (row, max speed): the mean over worlds of the trimmed world means; the row is the
    method, or the label of the runs that have one (``RunRecord.row``), the speed as
    :func:`speed_key` groups it (1.5 and 1.5000000001 are one cell).

    Expects records without duplicates (see :func:`drop_duplicates`).  Warns when one cell
    mixes runs of several policies (the table would average different models).
    """
    by_world: dict[CellKey, dict[WorldKey, list[RunRecord]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for r in records:
        by_world[(r.row, speed_key(r.max_speed))][(r.world_dir, r.world_id)].append(r)
    out: dict[CellKey, CellSummary] = {}
    for cell, worlds in sorted(by_world.items()):
        mix = policy_mix(r for runs in worlds.values() for r in runs)
        if mix is not None:
            warnings.warn(
                f"{cell[0]} at {cell[1]} m/s mixes runs of several policies: {mix}",
                ResultsWarning,
                stacklevel=2,
            )
        summaries = tuple(summarize_world(runs) for _, runs in sorted(worlds.items()))
        out[cell] = CellSummary(
            method=cell[0],
            max_speed=cell[1],
            worlds=summaries,
            metrics=_mean_metrics([w.metrics for w in summaries]),
        )
    return out
