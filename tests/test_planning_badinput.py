"""Bad input to the planner core raises TypeError/ValueError naming the value, never crashes."""

from __future__ import annotations

import numpy as np
import pytest

from adp import _core
from adp.planning import (
    DWASettings,
    GridSettings,
    MPPISettings,
    RobotLimits,
    Scan,
    ScanGrid,
    make_planner,
)
from adp.planning import schedules as S

DT = S.ddp(2.0, 20, 1.7)
GOOD = np.full(720, 3.0)


@pytest.fixture(scope="module")
def grid() -> ScanGrid:
    return ScanGrid().build(Scan(ranges=GOOD))


def _build(ranges, **kw):
    args = {"angle_min": -2.35, "angle_increment": 0.0065, "range_min": 0.1, "range_max": 30.0}
    args.update(kw)
    _core.ScanGrid().build(ranges, **args)


@pytest.mark.parametrize(
    "ranges,exc,needle",
    [
        (GOOD.astype(np.float32), TypeError, "float64"),
        (GOOD.astype(np.int64), TypeError, "float64"),
        (GOOD.reshape(2, 360), ValueError, "dimension"),
        (GOOD[::2], TypeError, "contiguous"),
        (np.array([]), ValueError, "1..1000000 beams"),
        (np.array([1.0, np.nan, 2.0]), ValueError, r"ranges\[1\]"),
        (np.array([1.0, 2.0, np.inf]), ValueError, r"ranges\[2\]"),
        ([1.0, 2.0], TypeError, "ranges"),
        ("abc", TypeError, "ranges"),
    ],
)
def test_bad_scan_ranges(ranges, exc, needle):
    with pytest.raises(exc, match=needle):
        _build(ranges)


@pytest.mark.parametrize(
    "kw,needle",
    [
        ({"angle_min": float("nan")}, "angle_min"),
        ({"angle_increment": 0.0}, "angle_increment"),
        ({"angle_increment": float("inf")}, "angle_increment"),
        ({"range_min": -1.0}, "range_min"),
        ({"range_max": 0.05}, "range_max"),
    ],
)
def test_bad_scan_geometry(kw, needle):
    with pytest.raises(ValueError, match=needle):
        _build(GOOD, **kw)


@pytest.mark.parametrize(
    "settings,needle",
    [
        (GridSettings(resolution=0.0), "grid.resolution"),
        (GridSettings(resolution=float("nan")), "grid.resolution"),
        (GridSettings(half_extent=-1.0), "grid.half_extent"),
        (GridSettings(resolution=0.005, half_extent=50.0), "cells per side"),
        (GridSettings(sensor_x=float("inf")), "grid.sensor_x"),
    ],
)
def test_bad_grid_settings(settings, needle):
    with pytest.raises(ValueError, match=needle):
        ScanGrid(settings)


def test_bad_grid_setting_keys():
    with pytest.raises(ValueError, match="unknown grid setting"):
        _core.ScanGrid({"grid.cells": 3})
    with pytest.raises(TypeError, match="grid.resolution"):
        _core.ScanGrid({"grid.resolution": "0.05"})


@pytest.mark.parametrize(
    "kwargs,exc,needle",
    [
        ({"limits": RobotLimits(v_max=-1.0)}, ValueError, "limits.v_max"),
        ({"limits": RobotLimits(v_min=3.0)}, ValueError, "limits.v_min"),
        ({"limits": RobotLimits(acc_v=float("nan"))}, ValueError, "limits.acc_v"),
        ({"planner": DWASettings(nv=0)}, ValueError, "planner.nv"),
        ({"planner": DWASettings(nv=201)}, ValueError, "planner.nv"),
        ({"planner": DWASettings(nv=1.5)}, TypeError, "planner.nv"),  # type: ignore[arg-type]
        ({"planner": MPPISettings()}, TypeError, "DWASettings"),
    ],
)
def test_bad_planner_settings(kwargs, exc, needle):
    with pytest.raises(exc, match=needle):
        make_planner("dwa", **kwargs)


@pytest.mark.parametrize(
    "settings,exc,needle",
    [
        ({"planner.samples": 0}, ValueError, "planner.samples"),
        ({"planner.sg_window": 4}, ValueError, "planner.sg_window"),
        ({"planner.temperature": 0.0}, ValueError, "planner.temperature"),
        ({"planner.sigma_v": True}, TypeError, "planner.sigma_v"),
        ({"planner.iterations": 2**70}, ValueError, "planner.iterations"),
        ({"nonsense": 1}, ValueError, "unknown setting"),
        ({3: 1}, TypeError, "keys must be str"),
        ([("a", 1)], TypeError, "dict"),
    ],
)
def test_bad_core_settings(settings, exc, needle):
    with pytest.raises(exc, match=needle):
        _core.Planner("mppi", settings, 0)


def test_bad_kind_and_seed():
    with pytest.raises(ValueError, match="kind"):
        make_planner("rrt")
    with pytest.raises(ValueError, match="kind"):
        _core.Planner("rrt")
    with pytest.raises(TypeError, match="kind"):
        _core.Planner(3)
    with pytest.raises(ValueError, match="seed"):
        make_planner("ddp", seed=-1)
    with pytest.raises(TypeError, match="seed"):
        make_planner("ddp", seed=1.5)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "call,exc,needle",
    [
        (lambda p, g: p.plan(g, (np.nan, 0), (0, 0), DT), ValueError, "goal x"),
        (lambda p, g: p.plan(g, (1, 0), (np.inf, 0), DT), ValueError, "state v"),
        (lambda p, g: p.plan(g, (1, 0), (0, np.nan), DT), ValueError, "state w"),
        (lambda p, g: p.plan(g, (1, 0), (1e9, 0), DT), ValueError, "implausible"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT, prev_cmd=(np.nan, 0)), ValueError, "prev_v"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT, max_speed=2.5), ValueError, "max_speed"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT, max_speed=0.0), ValueError, "max_speed"),
        (lambda p, g: p.plan(g, (1,), (0, 0), DT), TypeError, "goal"),
        (lambda p, g: p.plan(g, (1, 0), "ab", DT), TypeError, "state"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT.astype(np.float32)), TypeError, "dt"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), np.zeros(20)), ValueError, r"dt\[0\]"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), np.full(65, 0.01)), ValueError, "N"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT.reshape(4, 5)), ValueError, "dt"),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), np.repeat(DT, 2)[::2]), TypeError, "contiguous"),
        (lambda p, g: p.plan("grid", (1, 0), (0, 0), DT), TypeError, "Scan or a ScanGrid"),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, noise=np.zeros((550, 20, 2))),
            ValueError,
            "noise",
        ),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, noise=np.zeros((550, 21, 2), np.float32)),
            TypeError,
            "noise",
        ),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, noise=np.full((550, 21, 2), 2.0)),
            ValueError,
            "uniform",
        ),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, noise=np.full((550, 21, 2), np.nan)),
            ValueError,
            "noise",
        ),
        (lambda p, g: p.plan(g, (1, 0), (0, 0), DT, extra=np.zeros((2, 3))), ValueError, "extra"),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, extra=np.array([[0, 0, -1.0, 0]])),
            ValueError,
            "sigmas",
        ),
        (
            lambda p, g: p.plan(g, (1, 0), (0, 0), DT, extra=np.array([[np.nan, 0, 0, 0]])),
            ValueError,
            "extra",
        ),
    ],
)
def test_bad_plan_arguments(grid, call, exc, needle):
    p = make_planner("ddp")
    with pytest.raises(exc, match=needle):
        call(p, grid)
    assert p.plan(grid, (1, 0), (0, 0), DT).n_samples == 550  # still usable


def test_bad_output_buffers_and_unbuilt_grid(grid):
    core = _core.Planner("dwa")
    args = (grid.core, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, DT)
    with pytest.raises(ValueError, match="best_trajectory"):
        core.plan(*args, np.empty((20, 5)))
    ro = np.empty((21, 5))
    ro.flags.writeable = False
    with pytest.raises(TypeError, match="writable"):
        core.plan(*args, ro)
    with pytest.raises(ValueError, match="costs"):
        core.plan(*args, np.empty((21, 5)), np.empty(10))
    with pytest.raises(ValueError, match="not been built"):
        core.plan(_core.ScanGrid(), *args[1:], np.empty((21, 5)))
    with pytest.raises(ValueError, match="dwa planner draws no noise"):
        core.plan(*args, np.empty((21, 5)), noise=np.zeros((400, 20, 2)))
    with pytest.raises(ValueError, match="only accepted by the ddp"):
        core.plan(*args, np.empty((21, 5)), extra=np.zeros((1, 4)))
    with pytest.raises(ValueError, match="no noise"):
        make_planner("dwa").last_noise()


def test_bad_rollout_and_collides_arguments(grid):
    with pytest.raises(ValueError, match="controls"):
        _core.rollout({}, np.zeros((19, 2)), DT, 0.0, 0.0, 2.0, np.empty((21, 5)))
    with pytest.raises(ValueError, match="controls"):
        _core.rollout({}, np.full((20, 2), np.nan), DT, 0.0, 0.0, 2.0, np.empty((21, 5)))
    with pytest.raises(ValueError, match="poses"):
        grid.collides(np.array([[0.0, np.nan, 0.0]]), 0.2, 0.2)
    with pytest.raises(ValueError, match="half_length"):
        grid.collides(np.zeros((1, 3)), -0.2, 0.2)
    with pytest.raises(ValueError, match="poses"):
        grid.core.collides(np.zeros((3, 2)), 0.2, 0.2, np.zeros(3, np.uint8))
