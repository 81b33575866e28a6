"""Planner behaviour: settings defaults, determinism, threads, warm start, the DDP extras,
per-call maximum speed, and sanity of the chosen commands in simple scenes."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from adp import _core
from adp.planning import (
    CollisionSettings,
    DDPSettings,
    MPPISettings,
    PlannerConfig,
    Scan,
    ScanGrid,
    make_planner,
)
from adp.planning import schedules as S
from adp.planning.settings import KINDS, GridSettings, grid_dict
from adp.planning.synthetic import circle_scan, random_circles

KIND_NAMES = ["dwa", "mppi", "log_mppi", "ddp"]
DT = S.ddp(2.0, 20, 1.7)


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_python_defaults_equal_the_binding_defaults(kind):
    core = _core.default_settings(kind)
    py = PlannerConfig(kind=kind).core_dict()
    for key, value in py.items():
        assert core[key] == value, key
    # every planner-specific core default that this kind uses is mirrored in its dataclass
    fields = {f"planner.{f.name}" for f in dataclasses.fields(KINDS[kind])}
    assert fields <= set(core)


def test_grid_defaults_match_the_binding():
    grid = _core.ScanGrid(grid_dict(GridSettings()))
    default = _core.ScanGrid()
    assert (grid.n, grid.origin, grid.resolution, grid.sensor_pose) == (
        default.n, default.origin, default.resolution, default.sensor_pose
    )  # fmt: skip


def _grid(seed: int = 0) -> ScanGrid:
    rng = np.random.default_rng(seed)
    return ScanGrid().build(circle_scan(random_circles(rng, 14)))


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_same_seed_same_plans_and_reset(kind):
    grid = _grid()
    a, b = make_planner(kind, seed=7), make_planner(kind, seed=7)
    ra = [a.plan(grid, (3, 0.5), (0.5, 0), DT) for _ in range(3)]
    rb = [b.plan(grid, (3, 0.5), (0.5, 0), DT) for _ in range(3)]
    for x, y in zip(ra, rb, strict=True):
        assert (x.v, x.w) == (y.v, y.w)
        np.testing.assert_array_equal(x.costs, y.costs)
    a.reset(7)
    again = a.plan(grid, (3, 0.5), (0.5, 0), DT)
    assert (again.v, again.w) == (ra[0].v, ra[0].w)
    if kind != "dwa":
        other = make_planner(kind, seed=8).plan(grid, (3, 0.5), (0.5, 0), DT)
        assert not np.array_equal(other.costs, ra[0].costs)


def test_two_planners_on_two_threads_match_running_alone():
    grid = _grid(1)
    kinds = ["mppi", "ddp", "log_mppi", "dwa"]

    def run(kind: str) -> list[tuple[float, float]]:
        p = make_planner(kind, seed=3)
        return [(r.v, r.w) for r in (p.plan(grid, (3, 0), (0.4, 0), DT) for _ in range(15))]

    alone = {k: run(k) for k in kinds}
    results: dict[str, list[tuple[float, float]]] = {}
    threads = [threading.Thread(target=lambda k=k: results.__setitem__(k, run(k))) for k in kinds]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == alone


def test_one_planner_refuses_concurrent_use_and_grid_refuses_rebuild():
    grid = _grid(2)
    # a slow plan without big buffers: few samples, many collision checks per step
    big = make_planner(
        "mppi",
        planner=MPPISettings(samples=2000),
        collision=CollisionSettings(checks_per_step=60),
        seed=1,
    )
    dt = S.uniform(2.0, 64)
    errors: list[BaseException] = []
    started = threading.Event()

    def work() -> None:
        started.set()
        big.plan(grid, (3, 0), (0.4, 0), dt)

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    time.sleep(0.02)  # the plan takes far longer than this
    for call in (
        lambda: big.plan(grid, (3, 0), (0.4, 0), dt),
        lambda: grid.build(Scan(ranges=np.full(720, 2.0))),
    ):
        try:
            call()
        except RuntimeError as exc:
            errors.append(exc)
    t.join()
    assert len(errors) == 2, errors
    big.plan(grid, (3, 0), (0.4, 0), S.uniform(1.0, 2))  # usable again afterwards


def test_plan_builds_its_own_grid_from_a_scan_and_reports_build_time():
    scan = circle_scan(np.array([[1.5, 0.0, 0.3]]))
    p = make_planner("dwa")
    res = p.plan(scan, (3, 0), (0.5, 0), DT)
    assert res.counters.grid_build_ns > 0 and res.counters.ns > 0
    assert p.plan(_grid(), (3, 0), (0.5, 0), DT).counters.grid_build_ns == 0


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_planners_avoid_a_wall_ahead_and_reach_for_the_goal(kind):
    """A wall straight ahead: DWA and DDP pick a collision-free trajectory at once, MPPI pulls
    its samples off the wall within a few plans, Log-MPPI (tiny default noise) at least
    slows down; in free space every planner heads for the goal."""
    wall = np.array([[1.2, y, 0.1] for y in np.linspace(-0.6, 0.6, 7)])
    scan = circle_scan(wall)
    p = make_planner(kind, seed=2)
    results = [p.plan(scan, (4.0, 0.0), (0.8, 0.0), DT) for _ in range(12)]
    if kind == "log_mppi":
        assert results[-1].v < min(results[0].v, 0.8)
    else:
        assert not results[-1].best_collides
        assert results[-1].n_feasible > 0
    if kind in ("dwa", "ddp"):
        assert not any(r.best_collides for r in results)
    free = make_planner(kind, seed=2)
    for _ in range(8):
        res = free.plan(Scan(ranges=np.full(720, 40.0)), (4.0, 1.0), (0.8, 0.0), DT)
    assert res.v > 0.7  # full speed ahead ...
    assert res.best_trajectory[-1, 1] > 0.05  # ... bending toward the goal at +y


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_max_speed_is_respected(kind):
    p = make_planner(kind, seed=0)
    free = Scan(ranges=np.full(720, 40.0))
    for speed in (1.0, 1.5):
        res = p.plan(free, (10.0, 0.0), (speed, 0.0), DT, max_speed=speed, return_samples=True)
        assert res.v <= speed + 1e-12
        assert res.samples is not None and res.samples[:, :, 3].max() <= speed + 1e-12
        assert res.samples.shape == (res.n_samples, len(DT) + 1, 5)


def test_ddp_extra_samples_and_counters():
    grid = _grid(3)
    p = make_planner("ddp", planner=DDPSettings(samples=100, max_extra=4), seed=0)
    extra = np.array([[0.2, 0.0, 0.0, 0.0], [0.2, 0.5, 0.0, 0.0]])
    res = p.plan(grid, (3, 0), (0.3, 0), DT, extra=extra, return_samples=True)
    assert res.n_samples == 102 and len(res.costs) == 102
    assert res.controls is not None
    np.testing.assert_allclose(res.controls[100], np.tile([0.2, 0.0], (20, 1)))
    assert res.counters.rollout_steps == 102 * 20
    assert 0 < res.counters.collision_checks <= 102 * 20
    with pytest.raises(ValueError, match="max_extra"):
        p.plan(grid, (3, 0), (0.3, 0), DT, extra=np.zeros((5, 4)))


def test_ddp_without_feasible_sample_stops():
    ring = np.array([[0.0, 0.0, 0.2]])  # the robot sits inside an obstacle
    scan = circle_scan(ring, sensor_pose=(0.0, 0.0, 0.0))
    for kind in ("ddp", "dwa"):
        res = make_planner(kind).plan(scan, (3, 0), (0.0, 0.0), DT)
        assert res.n_feasible == 0 and res.best_index == -1 and (res.v, res.w) == (0.0, 0.0)
        assert np.all(np.isinf(res.costs))


def test_checks_per_step_scales_collision_checks():
    grid = ScanGrid().build(Scan(ranges=np.full(720, 40.0)))
    n1 = make_planner("dwa").plan(grid, (3, 0), (0.5, 0), DT).counters.collision_checks
    p3 = make_planner("dwa", collision=CollisionSettings(checks_per_step=3))
    n3 = p3.plan(grid, (3, 0), (0.5, 0), DT).counters.collision_checks
    assert n1 == 400 * 20 and n3 == 3 * n1
    spaced = make_planner("dwa", collision=CollisionSettings(max_check_spacing=0.02))
    assert spaced.plan(grid, (3, 0), (1.5, 0), DT).counters.collision_checks > n1


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_a_plan_reads_the_field_only_within_its_reach(kind):
    # A planner builds its own grid with the field only within the plan's reach; the same
    # plans on a grid built everywhere, and on one built for too short a reach (which the
    # plan extends), must be identical; and every sample stays within the reach.
    rng = np.random.default_rng(21)
    for trial in range(8):
        scan = circle_scan(random_circles(rng, 15), noise_std=0.002, rng=rng)
        T = float(rng.uniform(0.5, 4.0))
        dt = S.ddp(T, 20, 1.7) if trial % 2 else S.uniform(T, int(rng.integers(5, 30)))
        v0, w0 = float(rng.uniform(0.0, 2.0)), float(rng.uniform(-1.0, 1.0))
        vmax = float(rng.uniform(0.3, 2.0))
        goal = tuple(rng.uniform(-3.0, 3.0, 2))
        own, whole, short = (make_planner(kind, seed=trial) for _ in range(3))
        full = ScanGrid(own.config.grid).build(scan)
        clipped = ScanGrid(own.config.grid).build(scan, 0.0)
        got = [
            p.plan(g, goal, (v0, w0), dt, max_speed=vmax, return_samples=True)
            for p, g in ((own, scan), (whole, full), (short, clipped))
        ]
        for r in got[1:]:
            assert (r.v, r.w, r.best_index) == (got[0].v, got[0].w, got[0].best_index)
            for name in ("best_trajectory", "costs", "samples", "critics"):
                np.testing.assert_array_equal(getattr(r, name), getattr(got[0], name))
        reach = own.reach(dt, v0, vmax)
        assert own._grid is not None
        lo, hi = own._grid.core.window
        if reach < own.config.grid.half_extent - 0.2:
            assert 0 < lo and hi < own._grid.n - 1  # the own grid's field was partial
        assert clipped.core.window[0] <= lo and clipped.core.window[1] >= hi  # extended
        xy = np.abs(got[0].samples[:, :, :2]).max()
        half_diag = np.hypot(own.config.footprint.length, own.config.footprint.width) / 2
        assert xy <= reach - half_diag + 1e-9
