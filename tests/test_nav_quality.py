"""benchmarks/nav_quality.py: its jobs reach the episode (plant, the planners' acceleration
limit, generated post fields) and its summary counts what the rows say."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import nav_quality  # noqa: E402


def _job(directory: Path, **kw: object) -> dict[str, object]:
    job: dict[str, object] = {
        "worlds": "posts",
        "dir": str(directory),
        "plant": "barn",
        "planner_acc_v": 20.0,
        "method": "DDP",
        "speed": 1.5,
        "world": 0,
        "seed": 0,
        "poses": False,
    }
    job.update(kw)
    return job


def test_post_fields_are_generated_per_fill(tmp_path: Path) -> None:
    args = argparse.Namespace(posts="0.02,0.08", posts_count=2, posts_seed=3)
    sets = nav_quality.world_sets(args, tmp_path)
    assert [(name, ids) for name, _, ids in sets] == [("posts0.02", [0, 1]), ("posts0.08", [0, 1])]
    from adp.worlds.layout import load_world

    sparse = load_world(sets[0][1], 0).grid.sum()
    dense = load_world(sets[1][1], 0).grid.sum()
    assert 0 < sparse < dense


def test_the_planners_acceleration_limit_reaches_the_episode(tmp_path: Path) -> None:
    sets = nav_quality.world_sets(
        argparse.Namespace(posts="0.04", posts_count=1, posts_seed=11), tmp_path
    )
    directory = Path(sets[0][1])
    paper = nav_quality.run_one(_job(directory))
    traction = nav_quality.run_one(_job(directory, planner_acc_v=4.9))
    again = nav_quality.run_one(_job(directory))
    for row in (paper, traction):
        assert row["outcome"] in ("success", "collision", "timeout"), row
    assert paper["time"] == again["time"] and paper["final_pose"] == again["final_pose"]
    # Another model of the robot plans other commands: the episode differs.
    assert paper["final_pose"] != traction["final_pose"]


def test_summary_counts_outcomes_per_group() -> None:
    base = {"worlds": "w", "plant": "barn", "planner_acc_v": 20.0, "method": "DDP", "speed": 1.5}
    rows = [
        {**base, "world": 0, "seed": 0, "outcome": "success", "time": 10.0},
        {**base, "world": 1, "seed": 0, "outcome": "collision", "time": 3.0},
        {**base, "world": 2, "seed": 0, "outcome": "success", "time": 12.0},
        {**base, "speed": 2.0, "world": 0, "seed": 0, "outcome": "timeout", "time": 100.0},
    ]
    s = nav_quality.summarise(rows)
    assert [g["speed"] for g in s] == [1.5, 2.0]
    assert s[0]["episodes"] == 3 and s[0]["failures"] == ["1/0:collision"]
    assert abs(s[0]["success"] - 2 / 3) < 1e-12 and s[0]["mean_time_s"] == 11.0
    assert s[1]["timeout"] == 1.0 and s[1]["success"] == 0.0
