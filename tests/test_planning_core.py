"""Schedules, rollout, scan grid and footprint check of the C core against the numpy twin."""

from __future__ import annotations

import numpy as np
import pytest

from adp import _core
from adp.planning import GridSettings, RobotLimits, ScanGrid
from adp.planning import reference as ref
from adp.planning import schedules as S
from adp.planning.scan import Scan
from adp.planning.synthetic import circle_scan, random_circles

SCHEDULES = [
    ("uniform", lambda: S.uniform(2.0, 20), lambda: ref.schedule_uniform(2.0, 20)),
    ("ddp", lambda: S.ddp(2.0, 20, 1.7), lambda: ref.schedule_ddp(2.0, 20, 1.7)),
    ("ddp14", lambda: S.ddp(1.6, 15, 1.4), lambda: ref.schedule_ddp(1.6, 15, 1.4)),
    (
        "dec",
        lambda: S.adp_decremental(2.2, 22, 1.3, 0.4),
        lambda: ref.schedule_adp_decremental(2.2, 22, 1.3, 0.4),
    ),
    (
        "inc",
        lambda: S.adp_incremental(2.0, 7, 1.7, 0.2),
        lambda: ref.schedule_adp_incremental(2.0, 7, 1.7, 0.2),
    ),
    ("one", lambda: S.uniform(0.5, 1), lambda: ref.schedule_uniform(0.5, 1)),
    ("max", lambda: S.ddp(2.0, 64, 1.5), lambda: ref.schedule_ddp(2.0, 64, 1.5)),
]


@pytest.mark.parametrize("name,core,twin", SCHEDULES, ids=[s[0] for s in SCHEDULES])
def test_schedules_match_reference_and_sum_to_T(name, core, twin):
    dt, expected = core(), twin()
    np.testing.assert_allclose(dt, expected, rtol=0, atol=1e-12)
    assert np.all(dt > 0)


def test_ddp_schedule_values():
    dt = S.ddp(2.0, 20, 1.7)
    assert dt.sum() == pytest.approx(2.0, abs=1e-12)
    assert dt[0] == pytest.approx(2.0 * (1 / 20) ** 1.7)
    assert np.all(np.diff(dt) > 0)  # decremental fidelity: intervals grow along the horizon


def test_adp_alpha_one_is_uniform_and_incremental_reverses():
    np.testing.assert_allclose(S.adp_decremental(2.0, 10, 1.7, 1.0), np.full(10, 0.2), atol=1e-12)
    dec = S.adp_decremental(2.0, 20, 1.4, 0.3)
    np.testing.assert_array_equal(S.adp_incremental(2.0, 20, 1.4, 0.3), dec[::-1])
    np.testing.assert_array_equal(S.unconstrained([0.1, 0.05, 0.2]), [0.1, 0.05, 0.2])


@pytest.mark.parametrize(
    "call,needle",
    [
        (lambda: S.uniform(0.0, 20), "T"),
        (lambda: S.uniform(-1.0, 20), "T"),
        (lambda: S.uniform(float("nan"), 20), "T"),
        (lambda: S.uniform(2.0, 0), "N"),
        (lambda: S.uniform(2.0, 65), "N"),
        (lambda: S.ddp(2.0, 20, 0.0), "p"),
        (lambda: S.ddp(2.0, 20, float("nan")), "p"),
        (lambda: S.adp_decremental(2.0, 20, 1.4, 1.5), "alpha"),
        (lambda: S.adp_decremental(2.0, 20, 1.4, -0.1), "alpha"),
        (lambda: S.adp_incremental(2.0, 20, 1.4, float("nan")), "alpha"),
        (lambda: S.unconstrained([0.1, 0.0]), "dt[1]"),
        (lambda: S.unconstrained([0.1, float("nan")]), "dt[1]"),
        (lambda: S.unconstrained([]), "N"),
        (lambda: S.unconstrained([0.01] * 65), "N"),
        (lambda: S.unconstrained([0.1, 11.0]), "dt[1]"),
        (lambda: S.uniform(1e300, 2), "dt[0]"),
    ],
)
def test_schedule_errors_name_the_parameter(call, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        call()


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("sched", [0, 1, 3, 4, 6])
def test_rollout_matches_reference(seed, sched):
    rng = np.random.default_rng(seed)
    dt = SCHEDULES[sched][1]()
    lim = RobotLimits(acc_v=3.0, acc_w=6.0)
    u = np.stack([rng.uniform(-0.5, 2.5, len(dt)), rng.uniform(-5, 5, len(dt))], axis=1)
    out = np.empty((len(dt) + 1, 5))
    settings = {f"limits.{k}": v for k, v in lim.__dict__.items()}
    _core.rollout(settings, u, dt, 0.3, -0.2, 1.5, out)
    expected = ref.rollout(u[None], dt, 0.3, -0.2, lim, 1.5)[0]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-9)
    assert np.all(out[:, 3] <= 1.5 + 1e-12) and np.all(np.abs(out[:, 4]) <= 4.0 + 1e-12)
    # acceleration limits hold on every step
    assert np.all(np.abs(np.diff(out[:, 3])) <= 3.0 * dt + 1e-12)


def test_rollout_straight_and_turning_geometry():
    dt = S.uniform(2.0, 40)
    out = np.empty((41, 5))
    _core.rollout({}, np.tile([1.0, 0.0], (40, 1)), dt, 1.0, 0.0, 2.0, out)
    np.testing.assert_allclose(out[-1, :3], [2.0, 0.0, 0.0], atol=1e-12)
    _core.rollout({}, np.tile([0.0, 1.0], (40, 1)), dt, 0.0, 1.0, 2.0, out)
    np.testing.assert_allclose(out[-1, :3], [0.0, 0.0, 2.0], atol=1e-12)  # rotation in place


def _scan(seed: int, count: int = 14) -> Scan:
    rng = np.random.default_rng(seed)
    return circle_scan(random_circles(rng, count), noise_std=0.002, rng=rng)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("res", [0.05, 0.1])
def test_distance_field_matches_brute_force(seed, res):
    settings = GridSettings(resolution=res, half_extent=3.0)
    scan = _scan(seed)
    grid = ScanGrid(settings).build(scan)
    twin = ref.build_grid(scan, settings)
    assert grid.n == twin.n and grid.origin == twin.origin
    np.testing.assert_allclose(grid.distance_field(), twin.dist, rtol=0, atol=1e-12)
    got = grid.points()
    assert len(got) == len(twin.points)
    np.testing.assert_allclose(np.sort(got, axis=0), np.sort(twin.points, axis=0), atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_footprint_check_agrees_with_brute_force_within_a_cell(seed):
    """Random scans and poses: colliding with the box shrunk by a cell -> reported collision;
    free with the box grown by a cell -> reported free.  (The check is in fact exact.)"""
    rng = np.random.default_rng(100 + seed)
    res = [0.05, 0.1, 0.025][seed % 3]
    settings = GridSettings(resolution=res, half_extent=4.0, sensor_yaw=rng.uniform(-0.3, 0.3))
    scan = _scan(seed, count=20)
    grid = ScanGrid(settings).build(scan)
    pts = ref.scan_points(scan, settings)
    P = 1500
    poses = np.column_stack(
        [rng.uniform(-3.5, 3.5, P), rng.uniform(-3.5, 3.5, P), rng.uniform(-4, 4, P)]
    )
    hx, hy = rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.4)
    got = grid.collides(poses, hx, hy)
    shrunk = ref.box_collides(pts, poses, hx - res, hy - res)
    grown = ref.box_collides(pts, poses, hx + res, hy + res)
    assert np.all(got[shrunk]), "a pose colliding with the shrunk box was reported free"
    assert not np.any(got[~grown]), "a pose free with the grown box was reported colliding"
    np.testing.assert_array_equal(got, ref.box_collides(pts, poses, hx, hy))
    assert 0 < got.sum() < P


def test_empty_scan_and_out_of_range_beams_give_free_grid():
    scan = Scan(ranges=np.full(720, 40.0))  # all beyond range_max: no returns
    grid = ScanGrid().build(scan)
    assert grid.core.n_points == 0
    assert np.all(grid.distance_field() == ref.FAR)
    assert not grid.collides(np.zeros((1, 3)), 0.3, 0.3).any()


def test_sensor_pose_moves_the_endpoints():
    scan = Scan(ranges=np.array([1.0]), angle_min=0.0, angle_increment=0.01)
    grid = ScanGrid(GridSettings(sensor_x=0.5, sensor_y=-0.25, sensor_yaw=np.pi / 2)).build(scan)
    np.testing.assert_allclose(grid.points(), [[0.5, 0.75]], atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_a_grid_built_for_a_reach_extends_to_the_whole_field(seed):
    # build(scan, reach) computes the distance field only in the window where points within
    # `reach` of the base fall; the readers that may look anywhere (distance_field,
    # collides) extend it first, to exactly the field of a whole build
    rng = np.random.default_rng(seed)
    settings = GridSettings(resolution=[0.05, 0.1][seed % 2], half_extent=4.0)
    scan = _scan(seed, count=int(rng.integers(3, 25)))
    whole = ScanGrid(settings).build(scan)
    full = whole.distance_field()
    grid = ScanGrid(settings)
    n = whole.n
    for reach in (0.0, 0.4, float(rng.uniform(0.5, 3.5)), 10.0, np.inf):
        grid.build(scan, reach)
        lo, hi = grid.core.window
        r = settings.resolution
        if reach < 3.5:
            # the cells of [-reach, reach] and one more on either side, no more
            assert lo == int(np.floor((-reach - grid.origin) / r)) - 1 > 0
            assert hi == int(np.floor((reach - grid.origin) / r)) + 1 < n - 1
        else:
            assert (lo, hi) == (0, n - 1)
        np.testing.assert_array_equal(grid.distance_field(), full)
        assert grid.core.window == (0, n - 1)
    grid.build(scan, 0.4)
    poses = np.column_stack([rng.uniform(-3.5, 3.5, (300, 2)), rng.uniform(-3, 3, 300)])
    np.testing.assert_array_equal(grid.collides(poses, 0.3, 0.2), whole.collides(poses, 0.3, 0.2))
    assert grid.core.window == (0, n - 1)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="reach"):
            grid.build(scan, bad)
