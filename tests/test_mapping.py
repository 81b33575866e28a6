"""Occupancy mapping from synthetic laser scans of known obstacles (adp/csrc/mapping.c)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adp.planning.global_planner import MapSettings, OccupancyMap

N_BEAMS = 720
ANGLE_MIN = -2.35619
ANGLE_INC = 2 * 2.35619 / (N_BEAMS - 1)


def wall_scan(pose: tuple[float, float, float], wall_x: float, range_max: float = 30.0):
    """Ranges of a full scan against the infinite wall x = wall_x (inf where no hit)."""
    x, _, yaw = pose
    a = yaw + ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS)
    c = np.cos(a)
    with np.errstate(divide="ignore"):
        r = np.where(c > 1e-9, (wall_x - x) / c, np.inf)
    return np.where(r < range_max, r, np.inf)


def circle_scan(pose, centre, radius, range_max=30.0):
    """Ranges against one disc (inf where the beam misses)."""
    x, y, yaw = pose
    a = yaw + ANGLE_MIN + ANGLE_INC * np.arange(N_BEAMS)
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    m = np.array([x - centre[0], y - centre[1]])
    b = d @ m
    disc = b * b - (m @ m - radius * radius)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (t > 0) & (t < range_max), t, np.inf)


def small_map(**kw) -> OccupancyMap:
    base = dict(x_min=-1.0, x_max=5.0, y_min=-3.0, y_max=3.0, resolution=0.05, max_range=10.0)
    base.update(kw)
    return OccupancyMap(MapSettings(**base))


def centres(m: OccupancyMap):
    s = m.settings
    xs = s.x_min + (np.arange(s.shape[0]) + 0.5) * s.resolution
    ys = s.y_min + (np.arange(s.shape[1]) + 0.5) * s.resolution
    return np.meshgrid(xs, ys, indexing="ij")


def test_wall_is_occupied_space_before_it_free_behind_unknown() -> None:
    m = small_map()
    pose = (0.0, 0.0, 0.0)
    assert m.update(wall_scan(pose, 2.0), ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose) > 0
    occ = m.occupancy()
    X, Y = centres(m)
    # every occupied cell touches the wall x = 2
    assert occ.sum() > 50
    assert np.all(np.abs(X[occ == 1] - 2.0) <= 0.05)
    # the wall row is seen across |y| < 1.5 (within +-135 deg and 10 m), contiguously
    wall_i = m.cell_of(2.0, 0.0)[0]
    seen = occ[wall_i - 1 : wall_i + 1].any(axis=0)
    js = [m.cell_of(2.0, y)[1] for y in np.linspace(-1.5, 1.5, 31)]
    assert seen[js].all()
    # free in front, unknown behind
    front = (X > 0.2) & (X < 1.8) & (np.abs(Y) < 1.0)
    assert np.all(m.logodds[front] < 0)
    behind = X > 2.1
    assert np.all(m.logodds[behind] == 0)
    assert m.known().sum() == np.count_nonzero(m.logodds)


def test_circle_obstacle_and_saturation() -> None:
    m = small_map()
    pose = (0.0, 0.0, 0.3)
    ranges = circle_scan(pose, (2.5, 0.5), 0.3)
    for _ in range(20):
        m.update(ranges, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    occ = m.occupancy()
    X, Y = centres(m)
    d = np.hypot(X - 2.5, Y - 0.5)
    assert occ.sum() > 5
    assert np.all(np.abs(d[occ == 1] - 0.3) < 0.08)  # on the visible rim only
    assert m.logodds.max() == pytest.approx(m.settings.l_max)
    assert m.logodds.min() == pytest.approx(m.settings.l_min)


def test_max_range_beams_mark_only_free_space() -> None:
    m = small_map(max_range=3.0)
    pose = (0.0, 0.0, 0.0)
    no_return = np.full(N_BEAMS, np.inf)
    m.update(no_return, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    assert m.occupancy().sum() == 0
    X, Y = centres(m)
    r = np.hypot(X, Y)
    assert np.all(m.logodds[r > 3.0 + 0.08] == 0)  # clipped at the mapping range
    ahead = (r < 2.9) & (X > 0.1) & (np.abs(Y) < 0.5)
    assert np.all(m.logodds[ahead] < 0)
    # a wall beyond the mapping range is not marked either
    m2 = small_map(max_range=1.5)
    m2.update(wall_scan(pose, 2.0), ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    assert m2.occupancy().sum() == 0 and (m2.logodds < 0).any()
    # readings at range_max mean no return
    m3 = small_map()
    m3.update(np.full(N_BEAMS, 2.0), ANGLE_MIN, ANGLE_INC, 0.1, 2.0, pose)
    assert m3.occupancy().sum() == 0 and (m3.logodds < 0).any()


def test_invalid_readings_are_skipped() -> None:
    m = small_map()
    pose = (0.0, 0.0, 0.0)
    ranges = np.full(N_BEAMS, np.nan)
    ranges[:100] = 0.05  # below range_min
    assert m.update(ranges, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose) == 0
    assert not m.known().any()


def test_occupied_wins_within_a_scan_and_cells_change_their_mind() -> None:
    m = small_map()
    pose = (0.0, 0.0, 0.0)
    # beam 0 hits at 1 m straight ahead; beam 1, nearly parallel, passes that cell to 2 m
    ranges = np.array([1.0, 2.0])
    m.update(ranges, 0.0, 1e-4, 0.1, 30.0, pose)
    hit = m.cell_of(1.0, 0.0)
    assert m.occupancy()[hit] == 1
    assert m.logodds[hit] == pytest.approx(m.settings.l_occ)  # once per scan, not per beam
    # the obstacle leaves: repeated free evidence clears the cell
    for _ in range(15):
        m.update(np.array([2.0]), 0.0, 0.0, 0.1, 30.0, pose)
    assert m.occupancy()[hit] == 0
    m.reset()
    assert not m.known().any()


def test_single_beam_traversal_is_exact() -> None:
    """A beam marks exactly the cells its segment crosses (dense sampling as the oracle)."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        m = small_map(resolution=0.1)
        x, y = rng.uniform(0.0, 2.0), rng.uniform(-1.0, 1.0)
        a, r = rng.uniform(-math.pi, math.pi), rng.uniform(0.3, 2.5)
        m.update(np.array([r]), a, 0.0, 0.1, 30.0, (x, y, 0.0))
        t = np.linspace(0.0, 1.0, 20001)
        px, py = x + t * r * math.cos(a), y + t * r * math.sin(a)
        s = m.settings
        ii = np.floor((px - s.x_min) / s.resolution).astype(int)
        jj = np.floor((py - s.y_min) / s.resolution).astype(int)
        inside = (ii >= 0) & (ii < s.shape[0]) & (jj >= 0) & (jj < s.shape[1])
        sampled = set(zip(ii[inside].tolist(), jj[inside].tolist(), strict=True))
        hit = m.cell_of(px[-1], py[-1])
        free = {tuple(c) for c in np.argwhere(m.logodds < 0).tolist()}
        occ = {tuple(c) for c in np.argwhere(m.logodds > 0).tolist()}
        if hit in sampled:
            assert occ == {hit}
        assert free | occ <= sampled | {hit}
        assert len(sampled - free - occ) <= 1  # at most a cell touched in a sliver


def test_sensor_outside_map_and_beams_leaving_it() -> None:
    m = small_map()
    pose = (-2.0, 0.0, 0.0)  # a metre behind the map's edge, looking in
    m.update(wall_scan(pose, 2.0), ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    assert m.occupancy().sum() > 10
    m2 = small_map()
    pose2 = (4.8, 2.8, 0.7)  # near a corner, most beams leave the map
    m2.update(np.full(N_BEAMS, 20.0), ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose2)
    assert m2.occupancy().sum() == 0 and m2.known().any()


def test_float32_ranges_and_plan_on_map() -> None:
    m = small_map()
    pose = (0.0, 0.0, 0.0)
    ranges = wall_scan(pose, 2.0).astype(np.float32)
    m.update(ranges, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    path = m.plan((0.0, 0.0), (1.5, 0.5), inflation_m=0.2)
    assert path is not None and path.shape[1] == 2
    assert np.hypot(*(path[-1] - [1.5, 0.5])) < 0.1
    assert m.plan((0.0, 0.0), (3.0, 0.0), inflation_m=0.2) is None  # the wall spans the map


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(resolution=0.0),
        dict(x_max=-2.0),
        dict(l_free=0.5),
        dict(max_range=0.0),
        dict(y_min=float("nan")),
    ],
)
def test_bad_settings(kwargs) -> None:
    with pytest.raises(ValueError):
        small_map(**kwargs)


def test_bad_scans_raise_typed_errors() -> None:
    m = small_map()
    ok = np.ones(10)
    pose = (0.0, 0.0, 0.0)
    with pytest.raises(TypeError, match="ranges"):
        m.update(np.ones(10, dtype=np.int64), 0.0, 0.1, 0.1, 30.0, pose)
    with pytest.raises(TypeError, match="ranges"):
        m.update(np.ones(20)[::2], 0.0, 0.1, 0.1, 30.0, pose)
    with pytest.raises(ValueError):
        m.update(np.ones((2, 5)), 0.0, 0.1, 0.1, 30.0, pose)
    with pytest.raises(ValueError, match="sensor x"):
        m.update(ok, 0.0, 0.1, 0.1, 30.0, (float("nan"), 0.0, 0.0))
    with pytest.raises(ValueError, match="angle_increment"):
        m.update(ok, 0.0, float("inf"), 0.1, 30.0, pose)
    with pytest.raises(ValueError):
        m.update(ok, 0.0, 0.1, -1.0, 30.0, pose)
    with pytest.raises(ValueError):
        m.update(ok, 0.0, 0.1, 0.1, float("nan"), pose)
    assert not m.known().any()
    m.update(np.ones(0), 0.0, 0.1, 0.1, 30.0, pose)  # an empty scan is no error


def test_a_scan_equals_its_beams_one_by_one() -> None:
    # The core walks several beams at once (mapping.c, walk_lanes); the result must be the
    # union of the single beams: occupied where any beam hit, free wherever another beam
    # passed, whatever the order of the walks.
    rng = np.random.default_rng(5)
    pose = (1.0, 0.3, 0.4)
    ranges = circle_scan(pose, (3.0, 0.5), 0.4)
    ranges = np.where(rng.random(N_BEAMS) < 0.5, ranges, rng.uniform(0.2, 12.0, N_BEAMS))
    ranges[rng.random(N_BEAMS) < 0.05] = np.nan  # skipped readings among them
    whole = small_map()
    n_whole = whole.update(ranges, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
    occupied = np.zeros(whole.settings.shape, dtype=bool)
    touched = np.zeros(whole.settings.shape, dtype=bool)
    for k in range(N_BEAMS):
        one = np.full(N_BEAMS, np.nan)
        one[k] = ranges[k]
        m = small_map()
        m.update(one, ANGLE_MIN, ANGLE_INC, 0.1, 30.0, pose)
        occupied |= m.logodds > 0
        touched |= m.logodds != 0
    s = whole.settings
    want = np.where(occupied, s.l_occ, np.where(touched, s.l_free, 0.0)).astype(np.float32)
    np.testing.assert_array_equal(whole.logodds, want)
    assert n_whole == int(touched.sum())
    assert occupied.sum() > 50 and touched.sum() > 2000
