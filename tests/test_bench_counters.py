"""The wall-time counters the benchmarks read: the Navigator's map/replan counters and the
per-episode split of benchmarks/sim_bench.py (they must add up and reset with the episode)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from adp.envs.nav_env import ADPNavEnv

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import sim_bench  # noqa: E402


def test_navigator_counters_grow_and_reset(generated_worlds: Path) -> None:
    env = ADPNavEnv("dwa", "decremental", worlds=generated_worlds, system=False)
    try:
        env.reset(seed=0, options={"world_id": 0})
        nav = env.episode.navigator
        assert nav.map_ns == 0 and nav.replan_ns == 0
        a = env.mapping.initial_action()
        for _ in range(2):
            env.step(a)
        assert nav.map_ns > 0  # one map update per cycle
        assert nav.replan_ns > 0  # the first cycle always plans a global path
        assert nav.map_ns + nav.replan_ns < env.episode.planner_ns_total
        env.reset(seed=0, options={"world_id": 0})
        assert nav.map_ns == 0 and nav.replan_ns == 0
    finally:
        env.close()


def test_spread_ids_covers_the_range() -> None:
    ids = list(range(300))
    got = sim_bench.spread_ids(ids, 20)
    assert len(got) == 20 and got[0] == 0 and got[-1] == 299
    assert got == sorted(set(got))
    assert sim_bench.spread_ids([5, 1, 3], 20) == [1, 3, 5]


def test_the_planner_s_work_adds_the_core_clock(generated_worlds: Path) -> None:
    """Planner.work (what sim_bench splits the planner time by, and what the barn plant's
    latency model reads) adds every plan's counters; a cycle's share is a difference."""
    env = ADPNavEnv("dwa", "decremental", worlds=generated_worlds, system=False)
    try:
        planner = env.controller.planner
        env.reset(seed=0, options={"world_id": 0})
        before = planner.work.copy()
        env.step(env.mapping.initial_action())
        w = planner.work.minus(before)
        assert w.plans == env.cycles_per_decision and w.grid_builds == w.plans
        assert w.samples == 400 * w.plans  # DWA's 20 x 20 window
        assert w.rollout_steps > 0 and w.collision_checks > 0
        assert w.grid_ns > 0 and w.ns > 0
        assert w.grid_ns + w.ns < env.episode.planner_ns_total
        last = env.episode.last
        assert last is not None and last.work.plans == 1 and last.work.samples == 400
        assert np.isfinite(env.episode.planner_us_mean)
    finally:
        env.close()
