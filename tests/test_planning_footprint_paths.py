"""The exact footprint check on both of its paths (one pass over the bounding box's cells for
boxes of a few cells, the sub-box split for larger ones), with poses placed next to the scan
endpoints so that the distance field settles few of them: must equal brute force exactly."""

from __future__ import annotations

import numpy as np
import pytest

from adp.planning import reference as ref
from adp.planning.scan import ScanGrid
from adp.planning.settings import GridSettings
from adp.planning.synthetic import circle_scan, random_circles


@pytest.mark.parametrize("res", [0.02, 0.05, 0.1])
@pytest.mark.parametrize("half", [(0.254, 0.215), (0.06, 0.5), (0.9, 0.7), (0.03, 0.02)])
def test_check_equals_brute_force_near_endpoints(res: float, half: tuple[float, float]) -> None:
    rng = np.random.default_rng(int(res * 1000) + int(half[0] * 100))
    settings = GridSettings(resolution=res, half_extent=4.0)
    scan = circle_scan(random_circles(rng, 18, extent=3.5))
    grid = ScanGrid(settings).build(scan)
    pts = grid.points()
    hx, hy = half
    # poses within about a box size of an endpoint, any heading
    P = 2000
    base = pts[rng.integers(0, len(pts), P)]
    off = rng.normal(0.0, 0.6 * max(hx, hy), (P, 2))
    poses = np.column_stack([base + off, rng.uniform(-np.pi, np.pi, P)])
    got = grid.collides(poses, hx, hy)
    np.testing.assert_array_equal(got, ref.box_collides(pts, poses, hx, hy))
    assert 0 < got.sum() < P  # both outcomes


def test_check_outside_the_grid_and_on_its_edge() -> None:
    settings = GridSettings(resolution=0.05, half_extent=2.0)
    scan = circle_scan(np.array([[1.9, 0.0, 0.3], [0.0, 1.95, 0.2]]))
    grid = ScanGrid(settings).build(scan)
    pts = grid.points()
    xs = np.linspace(-2.6, 2.6, 53)
    poses = np.array([[x, y, a] for x in xs for y in (-2.1, 0.0, 1.9, 2.05) for a in (0.0, 0.7)])
    got = grid.collides(poses, 0.254, 0.215)
    np.testing.assert_array_equal(got, ref.box_collides(pts, poses, 0.254, 0.215))
