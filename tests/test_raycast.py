"""The C ray caster (adp._core.RayIndex) against its numpy twin and hand-computed cases."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from adp._core import RayIndex
from adp.sim import world
from adp.sim.laser import ANGLES, RANGE_MAX, cast_reference
from adp.worlds import geometry
from adp.worlds.layout import load_world as read_world


def cast(ix: RayIndex, x: float, y: float, heading: float, angles: np.ndarray, rmax: float = 30.0):
    out = np.empty(len(angles))
    ix.cast(x, y, heading, np.ascontiguousarray(angles, dtype=np.float64), out, rmax)
    return out


def test_single_circle_by_hand() -> None:
    ix = RayIndex(np.array([[1.0, 0.0]]), 0.5)
    a = np.array([0.0, 0.4, math.pi / 2, math.pi])
    d = cast(ix, 0.0, 0.0, 0.0, a)
    assert d[0] == pytest.approx(0.5, abs=1e-12)
    assert d[1] == pytest.approx(math.cos(0.4) - math.sqrt(0.25 - math.sin(0.4) ** 2), abs=1e-12)
    assert np.isinf(d[2]) and np.isinf(d[3])
    # heading is added to every angle
    assert cast(ix, 0.0, 0.0, -0.4, np.array([0.8]))[0] == pytest.approx(d[1], abs=1e-12)


def test_origin_inside_circle_gives_zero_and_max_range_cuts() -> None:
    ix = RayIndex(np.array([[0.0, 0.0], [5.0, 0.0]]), 0.1)
    assert cast(ix, 0.05, 0.0, 0.0, np.array([0.0, 2.0]))[0] == 0.0
    assert cast(ix, 1.0, 0.0, 0.0, np.array([0.0]), rmax=3.0)[0] == np.inf
    assert cast(ix, 1.0, 0.0, 0.0, np.array([0.0]), rmax=3.91)[0] == pytest.approx(3.9)
    assert cast(ix, 1.0, 0.0, 0.0, np.array([0.0]), rmax=math.inf)[0] == pytest.approx(3.9)


def test_empty_index_misses() -> None:
    ix = RayIndex(np.empty((0, 2)), 0.075)
    assert np.isinf(cast(ix, 0.0, 0.0, 0.0, ANGLES)).all()
    assert ix.n_circles == 0 and ix.grid_shape == (0, 0)


def test_origin_outside_the_grid_box() -> None:
    ix = RayIndex(np.array([[0.0, 0.0]]), 0.5)
    assert cast(ix, -10.0, 0.0, 0.0, np.array([0.0]))[0] == pytest.approx(9.5)
    assert np.isinf(cast(ix, -10.0, 0.0, math.pi, np.array([0.0]))[0])
    assert np.isinf(cast(ix, -10.0, 3.0, 0.0, np.array([0.0]))[0])


@pytest.mark.parametrize(
    ("cell", "n", "half", "r"),
    [
        (0.05, 200, 3.0, 0.075),
        (0.15, 200, 3.0, 0.075),
        (0.7, 200, 3.0, 0.075),
        (5.0, 200, 3.0, 0.075),
        (0.15, 15, 20.0, 0.3),
        (0.1, 40, 8.0, 0.05),
    ],
)
def test_matches_numpy_twin_on_random_circles(cell: float, n: int, half: float, r: float) -> None:
    # the sparse cases make most rays leap through empty space
    rng = np.random.default_rng(7)
    centres = rng.uniform(-half, half, (n, 2))
    ix = RayIndex(centres, r, cell=cell)
    angles = rng.uniform(-math.pi, math.pi, 500)
    for _ in range(20):
        x, y = rng.uniform(-1.3 * half, 1.3 * half, 2)
        if np.hypot(*(centres - [x, y]).T).min() <= r:
            continue
        got = cast(ix, x, y, 0.0, angles, 3.0 * half)
        want = cast_reference(centres, r, x, y, angles, 3.0 * half)
        np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
        np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)


def test_matches_numpy_twin_on_official_world(barn_dir) -> None:
    grid = read_world(barn_dir, 3).grid
    centres = world.world_circles(grid)
    ix = RayIndex(centres, geometry.CYLINDER_RADIUS)
    for x, y, h in [(-2.25, 3.0, 1.57), (-2.0, 4.8, 1.0), (-2.25, 11.0, -1.57), (-0.5, 2.0, 0.3)]:
        got = cast(ix, x, y, h, ANGLES, RANGE_MAX)
        want = cast_reference(centres, geometry.CYLINDER_RADIUS, x, y, ANGLES + h, RANGE_MAX)
        np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
        np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)


def test_tangent_rays_along_touching_rows() -> None:
    # a row of touching circles as in the walls: a ray grazing the row just below its top meets
    # the first circle near its top point; one just above the row misses everything
    c = np.stack([np.arange(10) * 0.15, np.zeros(10)], axis=1)
    ix = RayIndex(c, 0.075)
    d = cast(ix, -1.0, 0.0749, 0.0, np.array([0.0]))
    assert d[0] == pytest.approx(1.0 - math.sqrt(0.075**2 - 0.0749**2), abs=1e-9)
    assert np.isinf(cast(ix, -1.0, 0.0751, 0.0, np.array([0.0]))[0])
    # along the row's gaps' line the ray passes exactly through the touching points
    d = cast(ix, -1.0, 0.0, 0.0, np.array([0.0]))
    assert d[0] == pytest.approx(0.925, abs=1e-12)


def test_enclosed_cells_are_invisible(barn_dir) -> None:
    """Skipping cylinders ringed by 8 filled neighbours never changes a ray, from free space."""
    rng = np.random.default_rng(3)
    for idx in (0, 150, 299):
        grid = read_world(barn_dir, idx).grid
        full = world.world_circles(grid, skip_enclosed=False)
        kept = world.world_circles(grid)
        assert len(kept) < len(full) or not world.enclosed_cells(grid).any()
        a, b = RayIndex(full, 0.075), RayIndex(kept, 0.075)
        angles = rng.uniform(-math.pi, math.pi, 720)
        n = 0
        while n < 30:
            x, y = rng.uniform([-4.5, 0.0], [0.0, 10.0])
            if np.hypot(*(full - [x, y]).T).min() <= 0.075:
                continue
            n += 1
            np.testing.assert_array_equal(cast(a, x, y, 0.0, angles), cast(b, x, y, 0.0, angles))


def test_segments_by_hand_and_with_circles() -> None:
    seg = np.array([[2.0, -1.0, 2.0, 1.0], [0.0, 3.0, 4.0, 3.0]])
    ix = RayIndex(np.array([[1.0, 0.0]]), 0.2, segments=seg)
    assert ix.n_segments == 2
    d = cast(ix, 0.0, 0.0, 0.0, np.array([0.0, 0.3, math.pi / 2, math.pi]))
    assert d[0] == pytest.approx(0.8)  # the circle hides the wall behind it
    assert d[1] == pytest.approx(2.0 / math.cos(0.3))
    assert d[2] == pytest.approx(3.0)
    assert np.isinf(d[3])
    # a ray along a segment's own line meets its nearer end; from on the segment, 0
    along = RayIndex(np.empty((0, 2)), 0.0, segments=np.array([[1.0, 0.0, 3.0, 0.0]]))
    assert cast(along, 0.0, 0.0, 0.0, np.array([0.0]))[0] == pytest.approx(1.0)
    assert cast(along, 2.0, 0.0, 0.0, np.array([0.0]))[0] == 0.0
    # far apart shapes: the ray leaps through the empty cells between them
    far = RayIndex(np.array([[-40.0, -40.0]]), 0.1, segments=np.array([[50.0, -1.0, 50.0, 1.0]]))
    a = np.linspace(-0.0099, 0.0099, 101)  # the segment spans +-atan(1 / 100)
    want = 100.0 / np.cos(a)
    np.testing.assert_allclose(cast(far, -50.0, 0.0, 0.0, a, 200.0), want, atol=1e-9)


def test_out_may_alias_angles_and_index_is_reusable_from_threads() -> None:
    rng = np.random.default_rng(0)
    centres = rng.uniform(-3.0, 3.0, (100, 2))
    ix = RayIndex(centres, 0.1)
    want = cast(ix, 0.0, 0.0, 0.0, ANGLES)
    buf = ANGLES.copy()
    ix.cast(0.0, 0.0, 0.0, buf, buf, 30.0)
    np.testing.assert_array_equal(buf, want)
    results: list[np.ndarray] = []

    def work() -> None:
        for _ in range(50):
            results.append(cast(ix, 0.0, 0.0, 0.0, ANGLES))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 200
    for r in results:
        np.testing.assert_array_equal(r, want)


def walk_each(ix: RayIndex, x: float, y: float, heading: float, angles: np.ndarray, rmax: float):
    """Ray by ray (one angle per call): the grid walk of adp_rc_cast_one."""
    return np.array([cast(ix, x, y, heading, np.array([a]), rmax)[0] for a in angles])


@pytest.mark.parametrize(
    ("n", "half", "r", "segments"),
    [(300, 4.0, 0.075, False), (30, 10.0, 0.4, False), (120, 3.0, 0.075, True), (3, 1.0, 0.9, False)],
)
def test_scan_sweep_gives_the_walks_values_bit_for_bit(
    n: int, half: float, r: float, segments: bool
) -> None:
    # a scan (>= 64 evenly spaced angles) is cast by sweeping the shapes over the beams; every
    # value must be the walk's exactly: fans of 270 and 360 degrees and a narrow one, headings
    # beyond +-pi, short and unlimited ranges, origins inside circles and outside the grid
    rng = np.random.default_rng(11)
    centres = rng.uniform(-half, half, (n, 2))
    segs = rng.uniform(-half, half, (6, 4)) if segments else None
    ix = RayIndex(centres, r, segments=segs)
    fans = [ANGLES, np.linspace(-math.pi, math.pi, 720), np.linspace(0.0, 2 * math.pi, 361)[:-1],
            np.linspace(-0.2, 0.3, 64)]  # fmt: skip
    poses = [tuple(rng.uniform(-1.2 * half, 1.2 * half, 2)) + (rng.uniform(-9.0, 9.0),)
             for _ in range(12)]  # fmt: skip
    poses += [(centres[0, 0] + 0.3 * r, centres[0, 1], 0.5), (-3.0 * half, 0.0, 0.1)]
    poses += [(0.1, 0.2, 9.9e5), (0.1, 0.2, -3.0e7)]  # large headings (the latter walks)
    for fan in fans:
        for x, y, h in poses:
            for rmax in (0.5 * half, RANGE_MAX, math.inf):
                np.testing.assert_array_equal(
                    cast(ix, x, y, h, fan, rmax), walk_each(ix, x, y, h, fan, rmax)
                )


def test_scan_sweep_on_official_worlds(barn_dir) -> None:
    rng = np.random.default_rng(3)
    for wid in (0, 120, 299):
        centres = world.world_circles(read_world(barn_dir, wid).grid)
        ix = RayIndex(centres, geometry.CYLINDER_RADIUS)
        for _ in range(8):
            x, y, h = rng.uniform(-4.4, -0.1), rng.uniform(2.0, 13.0), rng.uniform(-3.2, 3.2)
            np.testing.assert_array_equal(
                cast(ix, x, y, h, ANGLES, RANGE_MAX), walk_each(ix, x, y, h, ANGLES, RANGE_MAX)
            )


def test_uneven_angles_are_cast_ray_by_ray() -> None:
    ix = RayIndex(np.array([[1.0, 0.0], [0.0, 2.0]]), 0.3)
    uneven = np.sort(np.random.default_rng(5).uniform(-2.0, 2.0, 100))
    got = cast(ix, 0.0, 0.0, 0.2, uneven)
    np.testing.assert_array_equal(got, walk_each(ix, 0.0, 0.0, 0.2, uneven, 30.0))
    assert np.isfinite(got).sum() > 10


def brute_clearance(centres: np.ndarray, r: float, segments: np.ndarray, x: float, y: float) -> float:
    """Distance from (x, y) to the nearest circle disc or segment, by brute force."""
    d = np.hypot(centres[:, 0] - x, centres[:, 1] - y) - r if len(centres) else np.array([np.inf])
    best = float(d.min())
    for x0, y0, x1, y1 in segments:
        ex, ey = x1 - x0, y1 - y0
        t = min(1.0, max(0.0, ((x - x0) * ex + (y - y0) * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(x - x0 - t * ex, y - y0 - t * ey))
    return best


@pytest.mark.parametrize("cell", [0.15, 0.4])
def test_clear_agrees_with_brute_force(cell: float) -> None:
    rng = np.random.default_rng(11)
    centres = rng.uniform(-3.0, 3.0, (60, 2))
    segments = np.array([[-4.0, -4.0, 4.0, -4.0], [4.5, -2.0, 4.5, 3.0]])
    ix = RayIndex(centres, 0.075, segments, cell)
    decided = {True: 0, False: 0}
    for _ in range(3000):
        x, y = rng.uniform(-6.0, 6.0, 2)
        d = float(rng.uniform(0.0, 1.5))
        true_d = brute_clearance(centres, 0.075, segments, x, y)
        if abs(true_d - d) < 1e-9:
            continue  # a tie within rounding may go either way
        got = ix.clear(x, y, d)
        assert got == (true_d > d), (x, y, d, true_d)
        decided[got] += 1
    assert min(decided.values()) > 500  # both answers, often
    # far outside the grid, an empty index, and bad input
    assert ix.clear(100.0, 100.0, 1.0) and not ix.clear(100.0, 100.0, 200.0)
    assert RayIndex(np.empty((0, 2)), 0.1).clear(0.0, 0.0, 5.0)
    for bad in [(math.nan, 0.0, 1.0), (0.0, 0.0, -1.0), (0.0, 0.0, math.inf)]:
        with pytest.raises(ValueError):
            ix.clear(*bad)
