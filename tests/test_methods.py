"""The paper's methods: names, schedule sources, and ADP-with-the-DDP-policy == DDP."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from adp.envs.actions import ActionMapping
from adp.errors import EvaluationError
from adp.evaluation.episode import make_env, policy_source, run_episode
from adp.evaluation.method_names import ABLATION_NAMES, METHOD_NAMES
from adp.evaluation.runner import eval_env_config
from adp.methods import METHODS, ddp_counterpart, get_method
from adp.planning import schedules


def test_every_table_method_is_defined() -> None:
    for name in METHOD_NAMES + ABLATION_NAMES:
        m = get_method(name)
        assert m.name == name
    assert get_method("DDP").system and not get_method("MPPI-DDP").system
    assert get_method("ADP-Unc").action_mode == "unconstrained"
    assert get_method("ADP-Inc").action_mode == "incremental"
    # Table III's training-set rows are ADP (the standalone system, decremental) by name.
    assert get_method("ADP-25") == replace(get_method("ADP"), name="ADP-25")
    assert {m.schedule for m in METHODS.values()} == {"uniform", "ddp", "policy"}


def test_each_adp_method_has_one_ddp_counterpart() -> None:
    expected = {"DWA-ADP": "DWA-DDP", "MPPI-ADP": "MPPI-DDP", "Log-MPPI-ADP": "Log-MPPI-DDP"}
    for name, m in METHODS.items():
        if m.needs_policy:
            assert ddp_counterpart(name) == expected.get(name, "DDP"), name
    with pytest.raises(ValueError, match="MPPI-DDP has no learned schedule"):
        ddp_counterpart("MPPI-DDP")


def test_unknown_method_lists_the_names() -> None:
    with pytest.raises(ValueError, match="known methods: DWA, DWA-DDP"):
        get_method("PPO")


def test_fixed_schedules_are_the_papers() -> None:
    ddp = ActionMapping("decremental").schedule(ActionMapping("decremental").initial_action())
    assert ddp.params == (2.0, 20.0, 1.7, 0.0)
    assert np.array_equal(ddp.dts, schedules.ddp(2.0, 20, 1.7))
    uni = ActionMapping("fixed").schedule(ActionMapping("fixed").initial_action())
    assert np.array_equal(uni.dts, schedules.uniform(2.0, 20)) and uni.checks_per_step == 1


def test_float32_policy_output_reaches_the_ddp_schedule_exactly() -> None:
    m = ActionMapping("decremental")
    a32 = m.initial_action().astype(np.float32)
    assert m.schedule(a32).params == (2.0, 20.0, 1.7, 0.0)


def test_unconstrained_actions_are_rescaled_to_the_horizon_cap() -> None:
    m = ActionMapping("unconstrained")
    c = m.schedule(np.ones(20))
    assert abs(c.dts.sum() - 2.0) < 1e-12 and np.allclose(c.dts, 0.1)
    c = m.schedule(-np.ones(20))
    assert np.allclose(c.dts, 0.02)


def test_a_repeated_action_reuses_its_schedule() -> None:
    m = ActionMapping("decremental")
    a = m.initial_action()
    first = m.schedule(a)
    assert m.schedule(a.copy()) is first  # the same action: the same (read-only) schedule
    assert not first.dts.flags.writeable
    b = a.copy()
    b[0] = 0.3
    other = m.schedule(b)
    assert other is not first and other.params != first.params
    fresh = ActionMapping("decremental").schedule(b)
    assert other.params == fresh.params and np.array_equal(other.dts, fresh.dts)
    assert m.schedule(a).params == first.params  # and back


@pytest.mark.parametrize("plant", ["barn", "ideal"])
def test_obstacle_term_shortcut_bound(plant: str) -> None:
    """nav_env skips the clearance when the nearest reading is beyond the laser's reach of the
    footprint plus d0: every point so far out is farther than d0 from the footprint, on
    either plant's laser (behind the base centre on ideal, ahead of it on barn)."""
    from adp.envs import nav_env
    from adp.sim import jackal

    x = jackal.laser_offset_x(plant)

    def clearance(r: float, a: np.ndarray) -> np.ndarray:
        px, py = x + r * np.cos(a), r * np.sin(a)
        dx = np.maximum(np.abs(px) - nav_env.HALF_LENGTH, 0.0)
        dy = np.maximum(np.abs(py) - nav_env.HALF_WIDTH, 0.0)
        return np.hypot(dx, dy)

    a = np.linspace(-np.pi, np.pi, 20001)
    reach = nav_env.laser_to_footprint(x)
    assert (clearance(reach + 1e-6, a) > 0.0).all()  # beyond the reach: off the footprint
    far_end = -math.copysign(nav_env.HALF_LENGTH, x)  # the corners at the other end
    corner = np.arctan2(nav_env.HALF_WIDTH, far_end - x)
    assert clearance(reach - 1e-6, np.array([corner]))[0] == 0.0  # and the bound is tight


@pytest.mark.slow
def test_adp_with_the_ddp_policy_reproduces_ddp_bit_for_bit(generated_worlds) -> None:
    results = {}
    for name, policy in (("DDP", None), ("ADP", "ddp")):
        method = get_method(name)
        env = make_env(method, generated_worlds, 2.0, eval_env_config(None))
        try:
            src = policy_source(method, env, policy)
            results[name] = run_episode(env, method, src, world_dir_name="gen", world_id=0, seed=3)
        finally:
            env.close()
    d, a = results["DDP"], results["ADP"]
    assert len(d.poses) > 80, "the episode must be long enough to mean something (4 s at 20 Hz)"
    assert np.array_equal(d.poses, a.poses)
    for f in ("success", "collision", "timeout", "time_s", "score", "optimal_time_s"):
        assert getattr(d.record, f) == getattr(a.record, f), f
    assert a.record.policy_path == "ddp" and d.record.policy_path is None


def test_policy_methods_need_a_policy_and_fixed_ones_refuse_it(generated_worlds) -> None:
    env = make_env(get_method("ADP"), generated_worlds, 1.5)
    try:
        with pytest.raises(EvaluationError, match="needs --policy"):
            policy_source(get_method("ADP"), env, None)
        with pytest.raises(EvaluationError, match="takes no --policy"):
            policy_source(get_method("DDP"), env, "ddp")
    finally:
        env.close()
