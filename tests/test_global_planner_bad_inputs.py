"""Bad inputs straight into the C binding (adp._core A* and mapping): typed errors, no crash."""

from __future__ import annotations

import numpy as np
import pytest

from adp import _core

G = np.zeros((4, 5), dtype=np.uint8)
OUT = np.empty((20, 2), dtype=np.int64)
LOG = ((0.0, 0.0, 0.1), (-0.4, 0.85, -2.0, 3.5))


def test_astar_output_buffer_checked() -> None:
    with pytest.raises(ValueError, match="path_out"):
        _core.astar(G, (0, 0), (3, 4), False, np.empty((19, 2), dtype=np.int64))
    with pytest.raises(TypeError, match="path_out"):
        _core.astar(G, (0, 0), (3, 4), False, np.empty((20, 2), dtype=np.int32))
    ro = OUT.copy()
    ro.flags.writeable = False
    with pytest.raises(TypeError, match="writable"):
        _core.astar(G, (0, 0), (3, 4), False, ro)
    with pytest.raises(TypeError):
        _core.astar(G, (0, 0), (3, 4), False, b"x" * 320)


def test_astar_arguments_checked() -> None:
    with pytest.raises(TypeError):
        _core.astar(G, (0, 0), (3,), False, OUT)
    with pytest.raises(TypeError):
        _core.astar(G, (0, 0.5), (3, 4), False, OUT)
    with pytest.raises(ValueError, match="outside"):
        _core.astar(G, (0, 0), (2**40, 4), False, OUT)
    with pytest.raises(OverflowError):
        _core.astar(G, (0, 0), (2**80, 4), False, OUT)
    with pytest.raises(TypeError, match="grid"):
        _core.astar(None, (0, 0), (3, 4), False, OUT)
    n, cost = _core.astar(G, (0, 0), (3, 4), False, OUT)
    assert n == 5 and cost == pytest.approx(3 * np.sqrt(2) + 1)


def test_inflate_checks_out_and_aliasing() -> None:
    with pytest.raises(ValueError, match="out"):
        _core.inflate(G, 1.0, False, np.empty((5, 4), dtype=np.uint8))
    g = G.copy()
    with pytest.raises(ValueError, match="share memory"):
        _core.inflate(g, 1.0, False, g)
    with pytest.raises(ValueError, match="radius"):
        _core.inflate(G, float("inf"), False, np.empty_like(G))
    one = G.copy()
    one[0, 0] = 1
    out = np.empty_like(G)
    _core.inflate(one, 1e300, False, out)  # a huge radius fills the grid, no overflow
    assert out.all()


def test_nearest_free_and_lookahead_checks() -> None:
    with pytest.raises(ValueError, match="outside"):
        _core.nearest_free(G, (-1, 0))
    assert _core.nearest_free(G, (2, 2)) == (2, 2)
    path = np.zeros((3, 2))
    with pytest.raises(ValueError, match="out"):
        _core.path_lookahead(path, (0.0, 0.0), 1.0, np.empty(3))
    with pytest.raises(TypeError):
        _core.path_lookahead(path.astype(np.float32), (0.0, 0.0), 1.0, np.empty(2))
    with pytest.raises(TypeError):
        _core.path_lookahead(np.zeros((3, 4))[:, ::2], (0.0, 0.0), 1.0, np.empty(2))


def _update(logodds, stamp, scan_id=1, ranges=None, **kw):
    args = dict(max_range=3.0, angle_min=0.0, inc=0.01, rmin=0.1, rmax=30.0, pose=(0.1, 0.1, 0))
    args.update(kw)
    return _core.map_update(
        logodds,
        stamp,
        scan_id,
        LOG[0],
        kw.get("log", LOG[1]),
        args["max_range"],
        np.ones(5) if ranges is None else ranges,
        args["angle_min"],
        args["inc"],
        args["rmin"],
        args["rmax"],
        args["pose"],
    )


def test_map_update_checks_buffers() -> None:
    lo = np.zeros((10, 10), dtype=np.float32)
    st = np.zeros((10, 10), dtype=np.int32)
    assert _update(lo, st) > 0
    with pytest.raises(TypeError, match="logodds"):
        _update(lo.astype(np.float64), st)
    with pytest.raises(ValueError, match="stamp"):
        _update(lo, np.zeros((10, 9), dtype=np.int32))
    with pytest.raises(TypeError, match="stamp"):
        _update(lo, st.astype(np.int64))
    with pytest.raises(ValueError, match="scan_id"):
        _update(lo, st, scan_id=0)
    with pytest.raises(ValueError, match="scan_id"):
        _update(lo, st, scan_id=2**30)
    with pytest.raises(ValueError, match="log-odds"):
        _update(lo, st, log=(-0.4, float("nan"), -2.0, 3.5))
    with pytest.raises(ValueError, match="log-odds"):
        _update(lo, st, log=(-0.4, 0.8, 2.0, -3.5))
    with pytest.raises(ValueError):
        _update(lo, st, max_range=float("nan"))
    with pytest.raises(ValueError):
        _update(lo, st, max_range=float("inf"), rmax=float("inf"))
    with pytest.raises(ValueError, match="sensor yaw"):
        _update(lo, st, pose=(0.0, 0.0, float("nan")))
    with pytest.raises(TypeError, match="ranges"):
        _update(lo, st, ranges=[1.0, 2.0])
    with pytest.raises(ValueError):
        _update(np.zeros((0, 10), dtype=np.float32), np.zeros((0, 10), dtype=np.int32))
    assert np.isfinite(lo).all()


def test_map_update_far_away_sensor_and_huge_ranges() -> None:
    lo = np.zeros((10, 10), dtype=np.float32)
    st = np.zeros((10, 10), dtype=np.int32)
    # a sensor a kilometre away, and absurd readings: nothing crashes, nothing is marked
    assert _update(lo, st, pose=(1000.0, 1000.0, 0.0)) == 0
    assert _update(lo, st, scan_id=2, ranges=np.full(5, 1e300), max_range=1e300) >= 0
    assert np.isfinite(lo).all()


def test_sight_goal_checks_its_inputs() -> None:
    path = np.array([[0.0, 0.0], [0.0, 3.0]])
    lo = np.zeros((30, 40), dtype=np.float32)
    geo = (-1.0, -1.0, 0.1)
    par = (2.0, 0.25, 0.25, 0.05)
    out = np.empty(2)
    _core.sight_goal(path, (0.0, 0.0), par, lo, geo, 0.0, out)
    np.testing.assert_allclose(out, [0.0, 2.0])
    with pytest.raises(ValueError, match="position"):
        _core.sight_goal(path, (np.nan, 0.0), par, lo, geo, 0.0, out)
    with pytest.raises(ValueError, match="lookahead and step"):
        _core.sight_goal(path, (0.0, 0.0), (2.0, 0.0, 0.25, 0.05), lo, geo, 0.0, out)
    with pytest.raises(ValueError, match="at most 1e6"):
        _core.sight_goal(path, (0.0, 0.0), (1e9, 1e-3, 0.25, 0.05), lo, geo, 0.0, out)
    with pytest.raises(ValueError, match="clearance and tolerance"):
        _core.sight_goal(path, (0.0, 0.0), (2.0, 0.25, np.inf, 0.05), lo, geo, 0.0, out)
    with pytest.raises(ValueError, match="resolution"):
        _core.sight_goal(path, (0.0, 0.0), par, lo, (0.0, 0.0, 0.0), 0.0, out)
    with pytest.raises(ValueError, match="path"):
        _core.sight_goal(np.zeros((0, 2)), (0.0, 0.0), par, lo, geo, 0.0, out)
    with pytest.raises(ValueError, match="path"):
        _core.sight_goal(np.array([[0.0, np.inf], [1.0, 1.0]]), (0.0, 0.0), par, lo, geo, 0.0, out)
    with pytest.raises(TypeError, match="logodds"):
        _core.sight_goal(path, (0.0, 0.0), par, lo.astype(np.float64), geo, 0.0, out)
    with pytest.raises(ValueError, match="out"):
        _core.sight_goal(path, (0.0, 0.0), par, lo, geo, 0.0, np.empty(3))
    # a robot far outside the map sees no obstacle: the farthest candidate
    _core.sight_goal(path, (1e300, -1e300), par, lo, geo, 0.0, out)
    assert np.all(np.isfinite(out))
