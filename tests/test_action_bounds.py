"""pipeline/action_bounds.py: where a schedule policy's decisions sit in its action box, split by
the outcome of their runs, and its docs blocks (scripts/doc_blocks.py)."""

from __future__ import annotations

import gzip
import json
import shutil
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "pipeline"))
sys.path.insert(0, str(REPO / "scripts"))
import action_bounds  # noqa: E402
import doc_blocks  # noqa: E402


def _decision(world: int, speed: float, outcome: str, params: list[float], dt1: float) -> str:
    return json.dumps({
        "world_id": world, "max_speed": speed, "seed": 0, "outcome": outcome, "step": 0,
        "t": 0.0, "free": 0.5, "nearest": 1.0, "params": params, "horizon": params[0],
        "steps": int(params[1]), "dt_first": dt1, "compute_ms": 0.5,
    })  # fmt: skip


def _policy(root: Path, name: str, mode: str, lines: list[str]) -> None:
    pol = root / "results/policies"
    pol.mkdir(parents=True, exist_ok=True)
    text = (REPO / "configs/adp.yaml").read_text()
    assert "action_mode: decremental" in text
    (pol / f"{name}.yaml").write_text(
        text.replace("action_mode: decremental", f"action_mode: {mode}")
    )
    ad = root / "results/adaptation"
    ad.mkdir(parents=True, exist_ok=True)
    with gzip.open(ad / f"{name}_barn.jsonl.gz", "wt") as f:
        f.write("\n".join(lines) + "\n")


def test_shares_at_the_bounds_and_the_corner_by_outcome(tmp_path: Path) -> None:
    corner = [2.2, 15.0, 1.0, 0.0]  # configs/adp.yaml: T [1.6, 2.2], N [15, 22], p [1.0, 2.4]
    inside = [2.0, 20.0, 1.7, 0.3]
    lines = [
        _decision(1, 2.0, "success", inside, 0.01),
        _decision(1, 2.0, "success", inside, 0.01),
        _decision(1, 2.0, "success", [2.199, 15.0, 1.0, 0.3], 0.02),  # within 1 % of the bounds
        _decision(2, 2.0, "collision", corner, 0.15),
        _decision(2, 2.0, "collision", [2.2, 22.0, 1.0, 0.0], 0.15),  # N at its top
    ]
    _policy(tmp_path, "x", "decremental", lines)
    _policy(tmp_path, "u", "unconstrained", lines[:1])
    assert action_bounds.default_names(tmp_path) == ["u", "x"]
    assert action_bounds.report("u", tmp_path) is None  # no schedule box
    rep = action_bounds.report("x", tmp_path)
    assert rep is not None and rep["ranges"]["N"] == [15.0, 22.0]
    ok, bad = rep["by_speed"]["2"]["success"], rep["by_speed"]["2"]["failure"]
    assert (ok["decisions"], ok["runs"], bad["decisions"], bad["runs"]) == (3, 1, 2, 1)
    assert ok["coarse_corner"] == pytest.approx(1 / 3)
    assert bad["coarse_corner"] == pytest.approx(1 / 2)
    assert bad["at_bound"]["N"] == {"low": 0.5, "high": 0.5}
    assert bad["at_bound"]["T"]["high"] == 1.0 and ok["at_bound"]["alpha"]["low"] == 0.0
    assert ok["dt_first_median"] == 0.01
    assert rep["ddp_dt_first"] == pytest.approx(2.0 * (1 / 20) ** 1.7)

    out = tmp_path / "results/tables/action_bounds_barn"
    (tmp_path / "benchmarks").mkdir()
    json_doc = {"policies": [rep]}
    out.parent.mkdir(parents=True)
    Path(f"{out}.json").write_text(json.dumps(json_doc))
    assert bad["coarse_corner_last"] == pytest.approx(1 / 2)  # both within the last 20
    bins = rep["by_free_space"]
    assert len(bins) == action_bounds.FREE_BINS  # every decision has free 0.5: one full bin
    assert sum(b["success"]["decisions"] + b["failure"]["decisions"] for b in bins) == 5
    block = doc_blocks.action_bounds(tmp_path)
    assert "| x | 2 | 1 / 1 | 33 % | 50 % | 50 % | 0.010 | 0.150 | 0.0123 |" in block
    assert "| x | 0.50-0.50 | 3 / 2 | 33 % | 50 % |" in block
    with pytest.raises(doc_blocks.GenerateError, match="no policy y"):
        doc_blocks.action_bounds(tmp_path, "results/tables/action_bounds_barn.json", "x,y")


def test_a_trace_line_without_the_four_actions_is_named(tmp_path: Path) -> None:
    _policy(tmp_path, "x", "decremental", [_decision(1, 1.0, "success", [2.0, 20.0], 0.01)])
    with pytest.raises(
        action_bounds.BoundsError, match=r"x_barn.jsonl.gz, line 1: params \[2.0, 20.0\]"
    ):
        action_bounds.report("x", tmp_path)


def test_the_failures_block_counts_both_directions_and_lists_the_traces(tmp_path: Path) -> None:
    def world(speed: float, wid: int, fails_a: int, fails_b: int) -> dict[str, object]:
        return {"max_speed": speed, "world_id": wid, "runs_a": 4, "fails_a": fails_a,
                "runs_b": 4, "fails_b": fails_b, "only_method_fails": fails_b == 0}  # fmt: skip

    trace = "results/tables/f_traces/A_2_w7_s0"
    tables = tmp_path / "results/tables"
    (tmp_path / "results/tables/f_traces").mkdir(parents=True)
    (tmp_path / f"{trace}.json").write_text(json.dumps({
        "record": {"time_s": 31.25, "optimal_time_s": 6.04},
        "last_decisions": [{"n_feasible": 3, "n_samples": 550}],
    }))  # fmt: skip
    (tables / "f.json").write_text(json.dumps({
        "method": "A", "baseline": "B",
        "worlds": [world(2.0, 7, 4, 0), world(2.0, 9, 1, 0), world(2.0, 5, 3, 1)],
        "traces": [{"max_speed": 2.0, "world_id": 7, "seed": 0, "png": f"{trace}.png",
                    "json": f"{trace}.json", "reproduced": True, "nearest_obstacle_m": 0.3,
                    "last_params": [[2.2, 15.0, 1.0, 0.0]]}],
    }))  # fmt: skip
    (tables / "r.json").write_text(json.dumps({
        "method": "B", "baseline": "A", "traces": [],
        "worlds": [world(2.0, 8, 2, 0), world(1.0, 8, 2, 0)],  # 1.0: not in A's listing
    }))  # fmt: skip
    block = doc_blocks.failures(tmp_path, "results/tables/f.json", "results/tables/r.json")
    assert "| 2 | 2 | 1 | 1 | 0 | 7 |" in block
    assert not [ln for ln in block.splitlines() if ln.startswith("| 1 |")]
    assert "| 2 | 7 | 0 | 31.2 | 6.0 | yes | 0.30 | 2.20, 15, 1.00, 0.00 | 3 of 550 |" in block
    shutil.rmtree(tables)
    with pytest.raises(doc_blocks.GenerateError, match="no file results/tables/f.json"):
        doc_blocks.failures(tmp_path, "results/tables/f.json")


def test_the_last_five_seconds_are_the_last_twenty_decisions_of_each_run() -> None:
    ranges = {"T": (1.6, 2.2), "N": (15.0, 22.0), "p": (1.0, 2.4), "alpha": (0.0, 0.6)}
    rows = []
    for step in range(25):  # the corner in the first 5 decisions only, listed out of order
        params = [2.2, 15.0, 1.0, 0.0] if step < 5 else [2.0, 20.0, 1.7, 0.0]
        rows.append(json.loads(_decision(3, 1.0, "collision", params, 0.1)) | {"step": 24 - step})
    s = action_bounds.summary(rows, ranges)
    assert s["coarse_corner"] == pytest.approx(5 / 25)
    assert s["coarse_corner_last"] == pytest.approx(5 / 20)  # steps 20-24 are the corner ones
