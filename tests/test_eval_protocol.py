"""The paper's protocol: trim n//4 runs from each end per world, 50 s for failures, mean over worlds."""

from __future__ import annotations

import pytest
from eval_support import make_record, outcome

from adp.evaluation.protocol import (
    FAILED_RUN_TIME_S,
    drop_duplicates,
    effective_time,
    kept_runs,
    summarize,
    summarize_world,
    trim_count,
)
from adp.evaluation.records import ResultsError, ResultsWarning, RunRecord

OT = 5.0


def _success(seed: int, time_s: float, **kw: object) -> RunRecord:
    return make_record(seed=seed, time_s=time_s, optimal_time_s=OT, **kw)


def _failure(seed: int, kind: str = "collision", time_s: float = 3.0, **kw: object) -> RunRecord:
    return make_record(seed=seed, time_s=time_s, optimal_time_s=OT, **outcome(kind), **kw)


@pytest.mark.parametrize(
    ("n", "trimmed", "kept"),
    [(0, 0, 0), (1, 0, 1), (2, 0, 2), (3, 0, 3), (4, 1, 2), (5, 1, 3), (7, 1, 5), (8, 2, 4),
     (19, 4, 11), (20, 5, 10), (21, 5, 11), (40, 10, 20)],
)  # fmt: skip
def test_trim_table(n: int, trimmed: int, kept: int) -> None:
    assert trim_count(n) == trimmed
    runs = [_success(i, 10.0 + i) for i in range(n)]
    assert len(kept_runs(runs)) == kept


def test_trim_count_rejects_negative() -> None:
    with pytest.raises(ValueError, match="n_runs"):
        trim_count(-1)


def test_twenty_runs_keep_the_middle_ten_by_score() -> None:
    # Times 10.5 .. 20 s (all above 2*OT, so every run has a different score), shuffled.
    runs = [_success(seed, 10.5 + 0.5 * ((seed * 7) % 20)) for seed in range(20)]
    kept = kept_runs(runs)
    by_score = sorted(runs, key=lambda r: r.score)
    assert kept == by_score[5:15]
    assert [r.time_s for r in sorted(kept, key=lambda r: r.time_s)] == [
        13.0 + 0.5 * i for i in range(10)
    ]


def test_equal_scores_rank_by_time() -> None:
    # Both fast runs score 0.5 (clipped at 2*OT); the slower one ranks below the faster one.
    fast, faster, slow, fail = _success(0, 9.0), _success(1, 6.0), _success(2, 30.0), _failure(3)
    assert fast.score == faster.score == 0.5
    assert kept_runs([fast, faster, slow, fail]) == [slow, fast]


def test_failed_run_counts_fifty_seconds() -> None:
    win, crash, stuck = (
        _success(0, 10.0),
        _failure(1, "collision", 3.0),
        _failure(2, "timeout", 100.0),
    )
    assert effective_time(win) == 10.0
    assert effective_time(crash) == effective_time(stuck) == FAILED_RUN_TIME_S == 50.0
    w = summarize_world([win, crash, stuck])  # 3 runs: nothing trimmed
    assert (w.n_runs, w.n_kept) == (3, 3)
    m = w.metrics
    assert m.time_s == pytest.approx((10.0 + 50.0 + 50.0) / 3)
    assert m.success == pytest.approx(1 / 3)
    assert m.collision == pytest.approx(1 / 3)
    assert m.timeout == pytest.approx(1 / 3)
    assert m.score == pytest.approx(win.score / 3)


def test_worlds_weigh_the_same_whatever_their_run_counts() -> None:
    a = [_success(i, 12.0, world_id=0) for i in range(4)]
    b = [_failure(i, world_id=1) for i in range(8)]
    cells = summarize(a + b)
    assert list(cells) == [("ADP", 1.5)]
    c = cells[("ADP", 1.5)]
    assert c.n_worlds == 2
    assert c.runs_per_world == (4, 8)
    assert c.metrics.success == pytest.approx(0.5)
    assert c.metrics.time_s == pytest.approx((12.0 + 50.0) / 2)


def test_summarize_separates_methods_and_speeds() -> None:
    runs = [_success(0, 12.0), _success(0, 12.0, max_speed=2.0), _failure(0, method="DDP")]
    cells = summarize(runs)
    assert set(cells) == {("ADP", 1.5), ("ADP", 2.0), ("DDP", 1.5)}
    assert cells[("DDP", 1.5)].metrics.success == 0.0


def test_a_speed_and_its_rounding_noise_are_one_cell() -> None:
    # 1.5 from the command line and 1.5 + 1e-10 from some JSON: one cell of two runs, not two
    # cells that a table keyed by speed_key would let one overwrite the other
    runs = [_success(0, 12.0), _success(1, 14.0, max_speed=1.5 + 1e-10)]
    cells = summarize(runs)
    assert list(cells) == [("ADP", 1.5)]
    assert cells[("ADP", 1.5)].worlds[0].n_runs == 2


def test_summarize_world_rejects_mixed_cells() -> None:
    with pytest.raises(ValueError, match="several"):
        summarize_world([_success(0, 12.0), _success(1, 12.0, world_id=3)])
    with pytest.raises(ValueError, match="no runs"):
        summarize_world([])


def test_duplicates_dropped_with_warning() -> None:
    first, again, other = _success(0, 12.0), _success(0, 30.0), _success(1, 12.0)
    with pytest.warns(ResultsWarning, match=r"ignored 1 duplicate runs .* ADP: 1"):
        assert drop_duplicates([first, again, other]) == [first, other]


def test_mixed_policies_warned() -> None:
    runs = [_success(0, 12.0, policy_version=1), _success(1, 12.0, policy_version=2)]
    with pytest.warns(ResultsWarning, match="mixes runs of several policies: version 1"):
        summarize(runs)


@pytest.mark.filterwarnings("ignore:worlds have different numbers of runs")
def test_tables_and_comparisons_refuse_a_row_of_two_policies() -> None:
    from adp.evaluation.paired import compare
    from adp.evaluation.tables import build_table

    one = [_success(s, 12.0, world_id=w, policy_version=1) for w in (0, 1) for s in (0, 1)]
    other = [_success(s, 12.0, world_id=w, policy_version=2) for w in (0, 1) for s in (2, 3)]
    base = [_success(s, 14.0, world_id=w, method="DDP") for w in (0, 1) for s in (0, 1)]
    build_table(one + base, kind="main")  # one policy per row: fine
    for call in (
        lambda: build_table(one + other + base, kind="main"),
        lambda: compare(one + other + base, "ADP", "DDP"),
    ):
        with pytest.raises(ResultsError) as err:
            call()
        msg = str(err.value)
        assert "row 'ADP' mixes runs of several policies" in msg
        assert "version 1 (policies/adp.pt): 4 runs" in msg and "version 2" in msg
        assert "--label" in msg
    # one checkpoint under two paths (its published copy) is one policy; the same version
    # published twice (a policy trained again from scratch) is two
    copy = [_success(s, 12.0, world_id=w, policy_version=1, policy_path="runs/a/policy-1.pt",
                     policy_created_unix=5.0) for w in (0, 1) for s in (2, 3)]  # fmt: skip
    same = [_success(r.seed, 12.0, world_id=r.world_id, policy_version=1, policy_created_unix=5.0)
            for r in one]  # fmt: skip
    build_table(same + copy + base, kind="main")
    again = [_success(r.seed, 12.0, world_id=r.world_id, policy_version=1, policy_created_unix=9.0)
             for r in other]  # fmt: skip
    with pytest.raises(ResultsError, match="version 1 published at unix time 5.000: 4 runs"):
        build_table(same + again + base, kind="main")
    # a mixed row that the table does not show is not in the way
    build_table(one + other + base, kind="main", methods=["DDP"])
    # the new version under its own label is a row of its own
    relabelled = [
        _success(r.seed, 12.0, world_id=r.world_id, policy_version=2, label="ADP v2") for r in other
    ]
    build_table(one + relabelled + base, kind="main")


def test_trim_note_says_what_was_dropped() -> None:
    from adp.evaluation.protocol import trim_note

    assert trim_note([4, 4]) == "4 runs per world, the 1 best and 1 worst dropped"
    assert trim_note([1]) == "1 run per world, none dropped"
    assert trim_note([2]) == "2 runs per world, none dropped"
    assert trim_note([20]) == "20 runs per world, the 5 best and 5 worst dropped"
    assert trim_note([4, 2, 8]) == (
        "2-8 runs per world (uneven across worlds or methods), the best and worst n/4 dropped "
        "at each end (0 of 2, 1 of 4, 2 of 8)"
    )
    with pytest.raises(ValueError, match="no runs"):
        trim_note([])
