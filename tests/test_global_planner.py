"""A* against a brute-force numpy oracle, inflation, snapping, and the lookahead point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adp.planning.global_planner import (
    inflate,
    lookahead_point,
    nearest_free,
    path_length,
    plan,
    plan_with_cost,
    radius_in_cells,
)

SQRT2 = math.sqrt(2.0)
MOVES = [(-1, 0), (0, 1), (1, 0), (0, -1), (-1, -1), (-1, 1), (1, 1), (1, -1)]


def _shift(a: np.ndarray, dr: int, dc: int, fill: float) -> np.ndarray:
    """out[r, c] = a[r + dr, c + dc] (fill outside)."""
    out = np.full_like(a, fill)
    rows, cols = a.shape
    rs = slice(max(0, -dr), min(rows, rows - dr))
    cs = slice(max(0, -dc), min(cols, cols - dc))
    rs2 = slice(max(0, dr), min(rows, rows + dr))
    cs2 = slice(max(0, dc), min(cols, cols + dc))
    out[rs, cs] = a[rs2, cs2]
    return out


def oracle_costs(blocked: np.ndarray, start: tuple[int, int], corner_cut: bool) -> np.ndarray:
    """Cost-to-come of every cell by vectorised Bellman-Ford relaxation (inf = unreachable)."""
    b = blocked.astype(bool)
    dist = np.full(b.shape, np.inf)
    dist[start] = 0.0
    while True:
        new = dist.copy()
        for dr, dc in MOVES:
            # reaching cell x from x + (dr, dc)
            cand = _shift(dist, dr, dc, np.inf) + (SQRT2 if dr and dc else 1.0)
            ok = ~b
            if dr and dc and not corner_cut:
                ok &= ~_shift(b, dr, 0, True) & ~_shift(b, 0, dc, True)
            new = np.where(ok, np.minimum(new, cand), new)
        if np.array_equal(new, dist):
            return dist
        dist = new


def check_path(path: np.ndarray, blocked: np.ndarray, start, goal, corner_cut: bool) -> float:
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == tuple(start) and tuple(path[-1]) == tuple(goal)
    assert not blocked[path[:, 0], path[:, 1]].any()
    steps = np.diff(path, axis=0)
    assert np.abs(steps).max(initial=1) == 1 and (np.abs(steps).sum(axis=1) > 0).all()
    cost = 0.0
    for (r, c), (dr, dc) in zip(path[:-1], steps, strict=True):
        if dr and dc:
            cost += SQRT2
            if not corner_cut:
                assert not blocked[r + dr, c] and not blocked[r, c + dc]
        else:
            cost += 1.0
    return cost


@pytest.mark.parametrize("corner_cut", [False, True])
def test_astar_matches_bruteforce_on_random_grids(corner_cut: bool) -> None:
    rng = np.random.default_rng(1234)
    reachable = unreachable = 0
    for _ in range(60):
        rows, cols = rng.integers(2, 25, size=2)
        grid = (rng.random((rows, cols)) < rng.uniform(0.1, 0.45)).astype(np.uint8)
        free = np.argwhere(grid == 0)
        if len(free) < 2:
            continue
        s, g = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        want = oracle_costs(grid, s, corner_cut)[g]
        got = plan_with_cost(grid, s, g, corner_cutting=corner_cut)
        if math.isinf(want):
            assert got is None
            unreachable += 1
            continue
        assert got is not None
        path, cost = got
        assert cost == pytest.approx(want, abs=1e-9)
        assert check_path(path, grid, s, g, corner_cut) == pytest.approx(want, abs=1e-9)
        reachable += 1
    assert reachable > 20 and unreachable > 3  # both branches were exercised


def test_astar_is_deterministic_and_start_equals_goal() -> None:
    grid = np.zeros((12, 12), dtype=np.uint8)
    a = plan(grid, (0, 0), (11, 5))
    b = plan(grid.copy(), (0, 0), (11, 5))
    assert a is not None and b is not None and np.array_equal(a, b)
    same = plan(grid, (3, 4), (3, 4))
    assert same is not None and same.tolist() == [[3, 4]]


def test_int8_and_bool_grids_accepted() -> None:
    g8 = np.zeros((6, 6), dtype=np.int8)
    g8[:5, 3] = -1  # non-zero, e.g. "unknown", counts as blocked
    path = plan(g8, (0, 0), (0, 5))
    assert path is not None and [5, 3] in path.tolist()  # around the end of the wall
    assert all(g8[r, c] == 0 for r, c in path)
    assert plan(g8.astype(bool), (0, 0), (0, 5)) is not None


def test_no_path_returns_none() -> None:
    grid = np.zeros((10, 10), dtype=np.uint8)
    grid[:, 5] = 1
    assert plan(grid, (0, 0), (9, 9)) is None
    # a diagonal wall: passable only by cutting corners
    diag = np.eye(6, dtype=np.uint8)[::-1].copy()
    assert plan(diag, (0, 0), (5, 5)) is None
    assert plan(diag, (0, 0), (5, 5), corner_cutting=True) is not None


def test_inflation_disk_and_square() -> None:
    grid = np.zeros((9, 9), dtype=np.uint8)
    grid[4, 4] = 1
    disk = inflate(grid, 2.0)
    rr, cc = np.mgrid[:9, :9]
    assert np.array_equal(disk, ((rr - 4) ** 2 + (cc - 4) ** 2 <= 4).astype(np.uint8))
    square = inflate(grid, 2.0, "square")
    assert np.array_equal(square, ((abs(rr - 4) <= 2) & (abs(cc - 4) <= 2)).astype(np.uint8))
    assert np.array_equal(inflate(grid, 0.5), grid)
    assert inflate(grid, 1.5).sum() == 9  # the 8 neighbours lie within sqrt 2
    assert grid.sum() == 1  # input untouched
    # edges clip, no wrap-around
    edge = np.zeros((5, 5), dtype=np.uint8)
    edge[0, 0] = 1
    assert inflate(edge, 1.0).sum() == 3 and inflate(edge, 1.0)[4, 4] == 0


def test_inflation_then_search() -> None:
    grid = np.zeros((11, 13), dtype=np.uint8)
    grid[5, 3:10] = 1  # a wall with gaps of 3 cells at either end
    path = plan(grid, (0, 6), (10, 6), inflation_cells=2)
    assert path is not None
    obs = np.argwhere(grid)
    d = np.sqrt(((path[:, None, :] - obs[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    assert d.min() > 2  # the path keeps clear of the inflated wall
    assert [5, 0] in path.tolist() or [5, 12] in path.tolist()
    assert plan(grid, (0, 6), (10, 6), inflation_cells=3) is None  # the gaps close
    assert radius_in_cells(0.3, 0.05) == pytest.approx(6.0)


def test_blocked_start_raises_or_snaps() -> None:
    grid = np.zeros((10, 10), dtype=np.uint8)
    grid[0:3, 0:3] = 1
    with pytest.raises(ValueError, match="start cell \\(1, 1\\) is blocked"):
        plan(grid, (1, 1), (9, 9))
    with pytest.raises(ValueError, match="goal cell"):
        plan(grid, (9, 9), (0, 0))
    path = plan(grid, (1, 1), (9, 9), snap=True)
    assert path is not None and tuple(path[0]) in {(1, 3), (3, 1)}
    # snapping happens on the inflated grid: the robot stands next to a wall
    wall = np.zeros((10, 10), dtype=np.uint8)
    wall[:, 0] = 1
    with pytest.raises(ValueError, match="blocked"):
        plan(wall, (5, 1), (5, 9), inflation_cells=2)
    snapped = plan(wall, (5, 1), (5, 9), inflation_cells=2, snap=True)
    assert snapped is not None and tuple(snapped[0]) == (5, 3)
    assert nearest_free(wall, (5, 0)) == (5, 1)
    assert nearest_free(np.ones((3, 3), np.uint8), (1, 1)) is None
    with pytest.raises(ValueError, match="no free cell"):
        plan(np.ones((3, 3), np.uint8), (1, 1), (0, 0), snap=True)


def test_out_of_bounds_start_raises_even_with_snap() -> None:
    grid = np.zeros((5, 5), dtype=np.uint8)
    for bad in [(-1, 0), (5, 0), (0, 5), (0, -3)]:
        with pytest.raises(ValueError, match="outside the grid"):
            plan(grid, bad, (0, 0))
        with pytest.raises(ValueError, match="outside the grid"):
            plan(grid, (0, 0), bad, snap=True)


@pytest.mark.parametrize(
    "grid, exc",
    [
        (np.zeros((5, 5), dtype=np.float64), TypeError),
        (np.zeros((5, 5), dtype=np.int64), TypeError),
        (np.zeros((5, 10), dtype=np.uint8)[:, ::2], TypeError),  # not contiguous
        (np.zeros((5,), dtype=np.uint8), ValueError),
        (np.zeros((2, 5, 5), dtype=np.uint8), ValueError),
        (np.zeros((0, 5), dtype=np.uint8), ValueError),
        ([[0, 0], [0, 0]], TypeError),
    ],
)
def test_bad_grids_raise(grid, exc) -> None:
    with pytest.raises(exc):
        plan(grid, (0, 0), (0, 1))
    with pytest.raises(exc):
        inflate(grid, 1.0)


def test_bad_arguments_raise() -> None:
    grid = np.zeros((5, 5), dtype=np.uint8)
    with pytest.raises(TypeError):
        plan(grid, (0.5, 0), (1, 1))  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        plan(grid, 3, (1, 1))  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        inflate(grid, -1.0)
    with pytest.raises(ValueError):
        inflate(grid, float("nan"))
    with pytest.raises(ValueError):
        inflate(grid, 1.0, "circle")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        radius_in_cells(0.3, 0.0)


def test_lookahead_point() -> None:
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    p, s = lookahead_point(path, (0.5, 0.3), 1.0)
    assert p == pytest.approx([1.5, 0.0]) and s == pytest.approx(1.5)
    p, s = lookahead_point(path, (1.0, -1.0), 2.0)  # around the corner
    assert p == pytest.approx([2.0, 1.0]) and s == pytest.approx(3.0)
    p, s = lookahead_point(path, (5.0, 5.0), 1.0)  # beyond the end: the goal
    assert p == pytest.approx([2.0, 2.0]) and s == pytest.approx(4.0)
    p, s = lookahead_point(path, (-3.0, 0.0), 0.0)  # before the start: the start
    assert p == pytest.approx([0.0, 0.0]) and s == 0.0
    p, _ = lookahead_point(np.array([[1.0, 1.0]]), (0.0, 0.0), 3.0)
    assert p == pytest.approx([1.0, 1.0])
    # repeated points (the official paths repeat their first cell) are harmless
    p, _ = lookahead_point(np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]]), (0.0, 0.0), 0.5)
    assert p == pytest.approx([0.0, 0.5])
    assert path_length(path) == pytest.approx(4.0)


def test_lookahead_bad_inputs() -> None:
    with pytest.raises(ValueError):
        lookahead_point(np.zeros((0, 2)), (0.0, 0.0), 1.0)
    with pytest.raises(ValueError):
        lookahead_point(np.zeros((3, 3)), (0.0, 0.0), 1.0)
    with pytest.raises(ValueError):
        lookahead_point(np.array([[0.0, np.nan], [1.0, 1.0]]), (0.0, 0.0), 1.0)
    with pytest.raises(ValueError):
        lookahead_point(np.zeros((2, 2)), (0.0, 0.0), -1.0)
    with pytest.raises(ValueError):
        lookahead_point(np.zeros((2, 2)), (float("inf"), 0.0), 1.0)
