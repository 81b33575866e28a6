"""The C planners against the numpy twin (adp.planning.reference) on fixed seeds, several
schedules and horizons: scoring, DWA selection, the DDP sampler, MPPI and Log-MPPI (the
sampling planners on the same noise, read back from the C planner)."""

from __future__ import annotations

import hashlib
import platform

import numpy as np
import pytest

from adp import _core
from adp.planning import (
    CollisionSettings,
    DDPSettings,
    DWASettings,
    Footprint,
    LogMPPISettings,
    MPPISettings,
    PlannerConfig,
    RobotLimits,
    ScanGrid,
    make_planner,
)
from adp.planning import reference as ref
from adp.planning import schedules as S
from adp.planning.synthetic import circle_scan, random_circles

SCHEDS = {
    "ddp20": S.ddp(2.0, 20, 1.7),
    "uniform10": S.uniform(1.6, 10),
    "dec22": S.adp_decremental(2.2, 22, 1.2, 0.5),
    "inc15": S.adp_incremental(2.0, 15, 1.7, 0.1),
    "unc5": S.unconstrained([0.05, 0.3, 0.1, 0.4, 0.2]),
}
ATOL = 1e-9


def _world(seed: int):
    rng = np.random.default_rng(seed)
    scan = circle_scan(random_circles(rng, 16, extent=3.5))
    return scan, ScanGrid().build(scan), ref.build_grid(scan)


def _eval_buffers(K: int, N: int) -> dict[str, np.ndarray]:
    """The output buffers of _core.evaluate for K samples of N steps."""
    return {
        "trajectories": np.empty((K, N + 1, 5)),
        "critics": np.empty((K, 7)),
        "collided": np.empty(K, np.uint8),
        "costs": np.empty(K),
        "hit_times": np.empty(K),
    }


def _scoring(cfg: PlannerConfig) -> ref.Scoring:
    return ref.Scoring(cfg.limits, cfg.footprint, cfg.collision, cfg.costs, cfg.resolved_weights())


@pytest.mark.parametrize("sched", list(SCHEDS))
@pytest.mark.parametrize("kind", ["dwa", "log_mppi"])
def test_scoring_matches_reference(sched, kind):
    dt = SCHEDS[sched]
    _, grid, twin = _world(1)
    cfg = PlannerConfig(
        kind=kind,
        collision=CollisionSettings(checks_per_step=2, max_check_spacing=0.1),
        footprint=Footprint(inflation=0.03),
    )
    rng = np.random.default_rng(7)
    K, N = 120, len(dt)
    u = np.stack([rng.uniform(0, 2, (K, N)), rng.uniform(-3, 3, (K, N))], axis=2)
    out = _eval_buffers(K, N)
    steps, checks = _core.evaluate(
        kind, cfg.core_dict(), grid.core, u, dt, 2.5, -0.4, 0.4, 0.2, 0.5, 0.0, 1.8, **out
    )
    exp = ref.score(twin, u, dt, (2.5, -0.4), (0.4, 0.2), (0.5, 0.0), 1.8, _scoring(cfg))
    np.testing.assert_allclose(out["trajectories"], exp["trajectories"], rtol=0, atol=ATOL)
    np.testing.assert_array_equal(out["collided"].astype(bool), exp["collided"])
    np.testing.assert_allclose(out["critics"], exp["critics"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(out["costs"], exp["costs"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(out["hit_times"], exp["hit_times"], rtol=0, atol=1e-12)
    assert (steps, checks) == (exp["rollout_steps"], exp["collision_checks"])
    assert 0 < exp["collided"].sum() < K  # the case exercises both outcomes


@pytest.mark.parametrize("sched", list(SCHEDS))
@pytest.mark.parametrize("seed", [2, 3])
def test_dwa_selection_matches_reference(sched, seed):
    dt = SCHEDS[sched]
    _, grid, twin = _world(seed)
    settings = DWASettings(nv=9, nw=11, window_dt=0.1)
    planner = make_planner("dwa", planner=settings)
    res = planner.plan(grid, (3.0, 1.0), (0.6, -0.3), dt, max_speed=1.5, prev_cmd=(0.5, 0.0))
    exp = ref.dwa(
        twin, dt, (3.0, 1.0), (0.6, -0.3), (0.5, 0.0), 1.5, _scoring(planner.config), settings
    )
    assert res.best_index == exp["best"]
    assert (res.v, res.w) == pytest.approx((exp["v"], exp["w"]), abs=ATOL)
    np.testing.assert_allclose(res.costs, exp["costs"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(res.best_trajectory, exp["trajectories"][exp["best"]], atol=ATOL)
    assert res.n_feasible == int((~exp["collided"]).sum())
    assert res.counters.collision_checks == exp["collision_checks"]


@pytest.mark.parametrize("sched", ["ddp20", "dec22", "unc5"])
def test_ddp_sampler_matches_reference_on_its_own_noise(sched):
    dt = SCHEDS[sched]
    _, grid, twin = _world(4)
    settings = DDPSettings(samples=200)
    planner = make_planner("ddp", planner=settings, seed=11)
    extra = np.array([[0.3, 0.0, 0.02, 0.0], [0.2, 1.0, 0.0, 0.1]])
    first = planner.plan(grid, (3.0, 0.0), (0.5, 0.0), dt, extra=extra)
    noise = planner.last_noise()
    assert noise.shape == (202, len(dt) + 1, 2)
    sc = _scoring(planner.config)
    exp = ref.ddp(
        twin, dt, (3.0, 0.0), (0.5, 0.0), (0.5, 0.0), 2.0, sc, settings, noise, (0.5, 0.0), extra
    )
    assert first.best_index == exp["best"]
    assert (first.v, first.w) == pytest.approx((exp["v"], exp["w"]), abs=ATOL)
    np.testing.assert_allclose(first.costs, exp["costs"], rtol=0, atol=ATOL)
    # the second plan seeds every 20th sample with the first command
    second = planner.plan(grid, (3.0, 0.0), (0.5, 0.0), dt, return_samples=True)
    exp2 = ref.ddp(twin, dt, (3.0, 0.0), (0.5, 0.0), (0.5, 0.0), 2.0, sc, settings,
                   planner.last_noise(), (first.v, first.w))  # fmt: skip
    np.testing.assert_allclose(second.controls, exp2["controls"], rtol=0, atol=ATOL)
    assert (second.v, second.w) == pytest.approx((exp2["v"], exp2["w"]), abs=ATOL)
    # injecting the same noise into a fresh planner reproduces the plan
    again = make_planner("ddp", planner=settings, seed=999)
    rep = again.plan(grid, (3.0, 0.0), (0.5, 0.0), dt, extra=extra, noise=noise)
    assert (rep.v, rep.w) == (first.v, first.w)


MPPI_VARIANTS = {
    "mppi": MPPISettings(samples=150, sg_window=5),
    "mppi_raw": MPPISettings(samples=150, normalise=0, temperature=0.2),
    "log_mppi": LogMPPISettings(samples=150),
}


@pytest.mark.parametrize("variant", list(MPPI_VARIANTS))
@pytest.mark.parametrize("sched", ["ddp20", "uniform10", "inc15"])
def test_mppi_matches_reference_including_warm_start(variant, sched):
    dt = SCHEDS[sched]
    _, grid, twin = _world(5)
    settings = MPPI_VARIANTS[variant]
    kind = "mppi" if isinstance(settings, MPPISettings) else "log_mppi"
    planner = make_planner(kind, planner=settings, seed=5)
    sc = _scoring(planner.config)
    state, goal = (0.8, 0.1), (3.0, 0.8)
    nominal = ref.mppi_initial(state, len(dt), sc.limits, 2.0)
    dts = [dt, dt, dt[::-1].copy()]  # the last plan changes the schedule
    for step, d in enumerate(dts):
        res = planner.plan(grid, goal, state, d, return_samples=True)
        exp = ref.mppi(
            twin, d, goal, state, state, 2.0, sc, settings, planner.last_noise(), nominal
        )
        if kind == "mppi" and step == 0:  # the same nominal: the same sequences, bit for bit
            np.testing.assert_array_equal(res.controls, exp["controls"])
        assert (res.v, res.w) == pytest.approx((exp["v"], exp["w"]), abs=ATOL), step
        np.testing.assert_allclose(res.costs, exp["costs"], rtol=1e-12, atol=ATOL)
        assert res.best_index == exp["best"]
        assert res.best_trajectory[-1, 0] > 0.5
        if step + 1 < len(dts):
            nominal = ref.mppi_warm_start(
                exp["nominal"], d, dts[step + 1], sc.limits, 2.0, settings.control_period
            )


def test_mppi_uniform_warm_start_is_a_one_step_shift():
    U = np.arange(20.0).reshape(10, 2)
    dt = S.uniform(1.0, 10)
    shifted = ref.mppi_warm_start(U, dt, dt, RobotLimits(v_max=100.0), 100.0, shift=0.1)
    np.testing.assert_array_equal(shifted, np.vstack([U[1:], U[-1:]]))


def test_log_mppi_scores_on_the_costmap_by_default():
    weights = PlannerConfig(kind="log_mppi").resolved_weights()
    assert weights.costmap > 0 and weights.obstacle == 0
    assert PlannerConfig(kind="mppi").resolved_weights().costmap == 0


def _evaluate_one_by_one(planner, grid, controls, dt, goal, state, prev, vmax):
    """_core.evaluate scores each sample alone (adp_eval_sample): the reference of the
    planners' four-samples-at-once scoring (adp_eval_sample4)."""
    K, N = controls.shape[0], len(dt)
    out = _eval_buffers(K, N)
    _core.evaluate(planner.kind, planner.config.core_dict(), grid.core,
                   np.ascontiguousarray(controls), dt, *goal, *state, *prev, vmax, **out)  # fmt: skip
    return out


def _cpu_has_avx2() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return platform.machine() == "x86_64" and " avx2" in f.read()
    except OSError:
        return False


@pytest.mark.parametrize(
    "kind, sched, checks",
    [
        ("mppi", "ddp20", 1),
        ("mppi", "unc5", 1),  # steps up to 0.4 s: |w dt| beyond 1 rad (libm), beyond 0.25
        ("log_mppi", "dec22", 1),  # the costmap critic
        ("ddp", "ddp20", 1),
        ("dwa", "inc15", 1),
        ("mppi", "uniform10", 3),  # several checks per step: sample by sample
    ],
)
def test_four_lane_scoring_is_bit_for_bit_the_scalar_one(kind, sched, checks):
    if _cpu_has_avx2():  # else both sides score sample by sample
        assert _core.VECTOR_LANES
    dt = SCHEDS[sched]
    settings = {"collision": CollisionSettings(checks_per_step=checks)}
    if kind in ("mppi", "log_mppi"):  # an odd sample count leaves a partial block of four
        cls = MPPISettings if kind == "mppi" else LogMPPISettings
        settings["planner"] = cls(samples=203, sigma_w=1.5)
    planner = make_planner(kind, seed=5, **settings)
    seen_hits = 0
    for seed in (6, 7, 8):
        _, grid, _ = _world(seed)
        goal, state, prev, vmax = (2.5, 0.8), (0.7, 0.9), (0.6, 0.5), 1.7
        res = planner.plan(grid, goal, state, dt, max_speed=vmax, prev_cmd=prev,
                           return_samples=True)  # fmt: skip
        one = _evaluate_one_by_one(planner, grid, res.controls, dt, goal, state, prev, vmax)
        np.testing.assert_array_equal(res.samples, one["trajectories"])
        np.testing.assert_array_equal(res.critics, one["critics"])
        seen_hits += int(one["collided"].sum())
        if sched == "unc5":  # the lanes take the libm branch of adp_sincos
            assert (np.abs(res.samples[:, 1:, 4] * dt) > 1.0).any()
    assert seen_hits > 0  # colliding lanes are among them


PINNED_NOISE = {  # sha256 prefixes of the second plan's noise, seed 123 (see the test)
    "mppi": "3b50e2e6f9ea0fd9",
    "log_mppi": "81bbe9a818c35599",
    "ddp": "69f5a32ec624e2eb",
}


@pytest.mark.skipif(
    platform.machine() != "x86_64" or platform.system() != "Linux",
    reason="pinned on x86-64 glibc (the ziggurat's rare path calls libm's log and exp)",
)
@pytest.mark.parametrize("kind", sorted(PINNED_NOISE))
def test_noise_streams_are_pinned(kind):
    """The planners' random streams (xoshiro256**, ziggurat normals, drawn in batches) are
    part of every committed result: the same seed must keep giving the same numbers.  The
    second plan also carries the generator's spare half-draw over from the first."""
    _, grid, _ = _world(1)
    planner = make_planner(kind, seed=123)
    planner.plan(grid, (2.0, 0.5), (0.5, 0.0), np.full(20, 0.1))
    planner.plan(grid, (2.0, 0.5), (0.5, 0.0), np.full(15, 0.1))
    noise = planner.last_noise()
    normals = noise[:, 1:] if kind == "ddp" else noise  # DDP's first row holds uniforms
    assert abs(normals.mean()) < 0.02 and abs(normals.std() - 1.0) < 0.02
    assert hashlib.sha256(noise.tobytes()).hexdigest()[:16] == PINNED_NOISE[kind]


@pytest.mark.parametrize("kind", ["mppi", "log_mppi", "ddp", "dwa"])
def test_a_plan_is_the_same_whether_or_not_it_returns_its_samples(kind):
    # MPPI stores the samples' trajectories only when they are asked for
    _, grid, _ = _world(9)
    runs = []
    for want in (False, True, False):
        planner = make_planner(kind, seed=4)
        res = [planner.plan(grid, (2.5, 0.3), (0.6, 0.2), SCHEDS["ddp20"], return_samples=want)
               for _ in range(3)]  # fmt: skip
        runs.append([(r.v, r.w, r.best_index, r.costs.tobytes(), r.best_trajectory.tobytes())
                     for r in res])  # fmt: skip
    assert runs[0] == runs[1] == runs[2]
