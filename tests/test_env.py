"""ADPNav-v0: the gymnasium contract, observations, reproducibility, rendering, lifetime."""

from __future__ import annotations

import gc
import math
import resource

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import adp  # noqa: F401  (registers ADPNav-v0)
from adp.config.schema import EnvConfig
from adp.envs.nav_env import ADPNavEnv
from adp.sim.bullet import pybullet as p


def make(worlds, **kw) -> ADPNavEnv:
    kw.setdefault("planner", "dwa")
    kw.setdefault("action_mode", "decremental")
    return ADPNavEnv(worlds=worlds, **kw)


def test_registered_on_import(generated_worlds) -> None:
    env = gym.make("ADPNav-v0", planner="dwa", worlds=generated_worlds)
    try:
        assert env.observation_space.shape == (732,)
    finally:
        env.close()


def test_obstacle_term_equals_the_rule_on_the_clearance(generated_worlds) -> None:
    """The term skips the clearance when the nearest reading is far: on scans far, near and
    at the bound it equals obstacle * (1 - d/d0)^2 for d < d0 computed on every scan."""
    from adp.envs import nav_env
    from adp.sim import laser

    env = make(generated_worlds)
    try:
        env.reset(seed=0)
        r = env.cfg.reward
        rng = np.random.default_rng(2)
        corners = [
            math.hypot(sx * nav_env.HALF_LENGTH - env.laser_x, sy * nav_env.HALF_WIDTH)
            for sx in (-1, 1)
            for sy in (-1, 1)
        ]
        assert env._laser_to_footprint == pytest.approx(max(corners), abs=1e-12)
        bound = env._laser_to_footprint + r.obstacle_distance
        applied = 0
        for case in range(300):
            ranges = rng.uniform(0.1, 3.0, laser.N_BEAMS)
            if case % 3 == 0:  # everything beyond the bound, some of it just beyond
                ranges = bound + rng.uniform(1e-9, 0.05, laser.N_BEAMS)
            elif case % 3 == 1:  # a cluster of points touching the footprint's side
                k = rng.integers(0, laser.N_BEAMS - 20)
                ranges[k : k + 20] = rng.uniform(0.18, 0.30, 20)
            env.episode.scan = ranges
            d = env._clearance()
            want = (
                r.obstacle * (1.0 - d / r.obstacle_distance) ** 2
                if d < r.obstacle_distance
                else 0.0
            )
            assert env._obstacle_term() == want, case
            applied += want > 0
        assert applied > 20  # the term does apply in the near cases
    finally:
        env.close()


def test_passes_gymnasium_env_checker(generated_worlds) -> None:
    """The default environment as it is (the barn plant, whose planner times are the latency
    model's); on the ideal plant the wall-clock planner times are the only non-reproducible
    part of an info, so it passes with measure_time=False."""
    env = gym.make("ADPNav-v0", worlds=generated_worlds)
    try:
        assert env.unwrapped.sim.plant_name == "barn"
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()
    env = make(generated_worlds, measure_time=False, config=EnvConfig(plant="ideal"))
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("plant", ["barn", "ideal"])
def test_the_latency_is_observed_and_reported(generated_worlds, plant: str) -> None:
    env = make(generated_worlds, config=EnvConfig(plant=plant))
    try:
        obs, info = env.reset(seed=3, options={"world_id": 0})
        k = env.mapping.dim
        # the ideal plant keeps the layout of the runs made before the plant (no latency entry)
        assert obs.shape == ((728 if plant == "barn" else 727) + k,)
        assert info["latency_ms"] == 0.0
        obs, _, _, _, info = env.step(env.mapping.initial_action())
        last = env.episode.last
        assert last is not None
        if plant == "barn":
            assert 0.0 < last.latency < 0.05 and info["latency_ms"] > 0.0
            assert obs[-1] == pytest.approx(min(1.0, last.latency / 0.1), rel=1e-6)
            assert info["planner_us"] == pytest.approx(1e3 * info["latency_ms"] * 5, rel=1e-6)
        else:
            assert last.latency == 0.0 and info["latency_ms"] == 0.0
    finally:
        env.close()


@pytest.mark.parametrize(
    ("mode", "k"), [("fixed", 2), ("decremental", 4), ("incremental", 4), ("unconstrained", 20)]
)
def test_observation_layout_per_action_mode(generated_worlds, mode: str, k: int) -> None:
    env = make(generated_worlds, action_mode=mode)
    try:
        obs, info = env.reset(seed=1, options={"world_id": 0})
        assert obs.shape == (728 + k,) and obs.dtype == np.float32
        assert env.action_space.shape == (k,)
        assert np.all(obs >= -1.0) and np.all(obs <= 1.0)
        a0 = env.mapping.initial_action()
        np.testing.assert_allclose(obs[720 : 720 + k], a0, atol=1e-6)  # previous action
        obs2, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.isfinite(r) and obs2.shape == obs.shape
        assert info["dts"] is not None and info["planner_us"] > 0
        for key in ("success", "collision", "timeout", "time", "score", "schedule"):
            assert key in info
    finally:
        env.close()


def _rollout(env: ADPNavEnv, seed: int, steps: int) -> tuple[np.ndarray, list[float]]:
    obs, _ = env.reset(seed=seed, options={"world_id": 1})
    a = env.mapping.initial_action()
    rewards = []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(a)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(env.trajectory), rewards


def test_reset_with_seed_reproduces_the_episode_exactly(generated_worlds) -> None:
    env = make(generated_worlds, planner="mppi")
    other = make(generated_worlds, planner="mppi")
    try:
        t1, r1 = _rollout(env, 5, 12)
        t2, r2 = _rollout(other, 5, 12)  # another instance, same seed
        t3, r3 = _rollout(env, 5, 12)  # the same instance after other episodes
        assert np.array_equal(t1, t2) and r1 == r2
        assert np.array_equal(t1, t3) and r1 == r3
        t4, _ = _rollout(env, 6, 12)
        assert not np.array_equal(t1[-1], t4[-1])
    finally:
        env.close()
        other.close()


def test_rgb_array_render_shows_the_robots_view(generated_worlds) -> None:
    env = make(generated_worlds, render_mode="rgb_array")
    try:
        env.reset(seed=0, options={"world_id": 0})
        env.step(env.mapping.initial_action())
        img = env.render()
        assert img is not None and img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
        # Trajectory drawn in greens: some pixels are clearly green.
        g = (img[..., 1].astype(int) - img[..., 0].astype(int) > 60) & (img[..., 2] < 160)
        assert g.sum() > 5
    finally:
        env.close()


def test_bad_arguments_are_clear(generated_worlds) -> None:
    with pytest.raises(ValueError, match="action mode"):
        make(generated_worlds, action_mode="sideways")
    with pytest.raises(ValueError, match="render_mode"):
        make(generated_worlds, render_mode="human")
    env = make(generated_worlds)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="4 values"):
            env.step(np.zeros(3, dtype=np.float32))
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array([np.nan, 0, 0, 0], dtype=np.float32))
    finally:
        env.close()


def _rss_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def test_closing_and_reopening_many_envs_leaks_nothing(generated_worlds) -> None:
    clients = []
    env = make(generated_worlds)
    env.reset(seed=0, options={"world_id": 0})
    env.close()
    gc.collect()
    before = _rss_kb()
    for i in range(25):
        env = make(generated_worlds)
        env.reset(seed=i, options={"world_id": i % 3})
        env.step(env.mapping.initial_action())
        clients.append(env.sim.client)
        env.close()
    gc.collect()
    grown_mb = (_rss_kb() - before) / 1024
    assert all(p.getConnectionInfo(physicsClientId=c)["isConnected"] == 0 for c in clients)
    assert grown_mb < 60, f"resident memory grew by {grown_mb:.1f} MB over 25 environments"


def test_barn_timeout_truncates_without_a_penalty(generated_worlds) -> None:
    """The BARN timeout ends the episode as a truncation (bootstrapped, no reward of its own):
    the observation has no clock, so a timeout penalty could not be predicted from it."""
    from adp.config.schema import EnvConfig

    env = make(generated_worlds, config=EnvConfig(planner="dwa", timeout=2.0))
    try:
        env.reset(seed=0, options={"world_id": 0})
        a = env.mapping.initial_action()
        while True:
            _, r, term, trunc, info = env.step(a)
            if term or trunc:
                break
        assert info["timeout"] and not (info["success"] or info["collision"])
        assert trunc and not term
        assert not info["truncated_by_decisions"]
        # Only the per-decision terms: time -0.5, progress at most 10 x (2 m/s x 0.25 s).
        assert -2.0 < r < 6.0
    finally:
        env.close()


def test_decision_cap_truncates_too(generated_worlds) -> None:
    from adp.config.schema import EnvConfig

    env = make(generated_worlds, config=EnvConfig(planner="dwa", max_decisions=3))
    try:
        env.reset(seed=0, options={"world_id": 0})
        a = env.mapping.initial_action()
        outs = [env.step(a)[2:] for _ in range(3)]
        assert [(t, tr) for t, tr, _ in outs] == [(False, False), (False, False), (False, True)]
        assert outs[-1][2]["truncated_by_decisions"]
    finally:
        env.close()


def test_reset_sets_the_episode_speed_which_the_observation_shows(generated_worlds) -> None:
    env = make(generated_worlds)
    try:
        k = env.mapping.dim
        obs, _ = env.reset(seed=0, options={"world_id": 0})
        assert obs[720 + k + 2] == pytest.approx(env.cfg.max_speed / 2.0)
        obs, _ = env.reset(seed=0, options={"world_id": 0, "max_speed": 1.0})
        assert obs[720 + k + 2] == pytest.approx(0.5)
        assert env.episode.settings.max_speed == env.episode.navigator.settings.max_speed == 1.0
        for _ in range(8):
            obs, *_ = env.step(env.mapping.initial_action())
        assert obs[720 + k] * 2.0 <= 1.0 + 1e-6, "the robot keeps to the episode's speed"
        with pytest.raises(ValueError, match="reset option max_speed.*2.5"):
            env.reset(seed=0, options={"max_speed": 2.5})
        obs, _ = env.reset(seed=0, options={"world_id": 0})  # no option: the env's own speed
        assert obs[720 + k + 2] == pytest.approx(env.cfg.max_speed / 2.0)
    finally:
        env.close()
    with pytest.raises(ValueError, match="max_speed must be in .*3.0"):
        make(generated_worlds, max_speed=3.0)


def test_the_planners_model_limits_are_configurable(generated_worlds) -> None:
    """The planners keep the paper's model (the unicycle with the controller's limits) unless
    env.planner_acc_v / planner_acc_w say otherwise: model mismatch is a setting to study."""
    env = make(generated_worlds)
    try:
        lim = env.controller.planner.config.limits
        assert (lim.acc_v, lim.acc_w) == (20.0, 25.0)
    finally:
        env.close()
    env = make(generated_worlds, config=EnvConfig(planner_acc_v=4.9, planner_acc_w=12.0))
    try:
        lim = env.controller.planner.config.limits
        assert (lim.acc_v, lim.acc_w, lim.v_max, lim.w_max) == (4.9, 12.0, 2.0, 4.0)
        env.reset(seed=0, options={"world_id": 0})
        env.step(env.mapping.initial_action())  # plans with them
    finally:
        env.close()


def test_a_policy_of_either_plant_acts_on_the_other(generated_worlds, tmp_path) -> None:
    """The layouts differ by the barn plant's last entry, the latency: an ideal-plant policy is
    fed the barn observation without it, a barn-plant policy the ideal one with a 0 (the
    policy runner refuses any other size)."""
    from adp.checkpoints import publish_policy
    from adp.envs.observation import observation_size
    from adp.evaluation.episode import policy_source
    from adp.methods import get_method
    from adp.policy import ActorSpec, build_actor

    method = get_method("DWA-ADP")
    for trained, run_on in (("ideal", "barn"), ("barn", "ideal")):
        env = make(generated_worlds, config=EnvConfig(plant=run_on))
        try:
            k = env.mapping.dim
            actor = build_actor(
                ActorSpec(obs_dim=observation_size(k, trained), action_dim=k), seed=0
            )
            path = publish_policy(
                tmp_path / trained, actor, version=1, updates=0, transitions_seen=0, config_hash="x"
            )
            source = policy_source(method, env, str(path))
            obs, _ = env.reset(seed=0, options={"world_id": 0})
            assert obs.shape == (observation_size(k, run_on),)
            assert source.fn(obs).shape == (k,)
        finally:
            env.close()
