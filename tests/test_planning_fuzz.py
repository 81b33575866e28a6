"""Bounded property-based fuzzing of the planner binding: arbitrary arrays, dtypes, shapes,
values and settings go in; only a result or TypeError/ValueError may come out (a crash of
the process fails the whole run).  About 2,500 cases in total."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from adp import _core

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
DTYPES = st.sampled_from([np.float64, np.float64, np.float64, np.float32, np.int64, np.uint8])
FLOAT_ELEMENTS = {"float64": st.floats(width=64), "float32": st.floats(width=32)}
FAST = settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def arrays(max_dims: int = 3, max_side: int = 30):
    return DTYPES.flatmap(
        lambda dt: hnp.arrays(
            dt,
            hnp.array_shapes(min_dims=0, max_dims=max_dims, min_side=0, max_side=max_side),
            elements=FLOAT_ELEMENTS.get(np.dtype(dt).name),
        )
    )


def maybe_strided(a: np.ndarray, flip: bool) -> np.ndarray:
    return a[::-1] if flip and a.ndim >= 1 and a.shape[0] > 1 else a


@FAST
@given(ranges=arrays(2, 800), flip=st.booleans(), amin=FLOATS, inc=FLOATS, rmin=FLOATS, rmax=FLOATS)
def test_fuzz_scan_grid_build(ranges, flip, amin, inc, rmin, rmax):
    g = _core.ScanGrid({"grid.half_extent": 2.0})
    try:
        g.build(maybe_strided(ranges, flip), amin, inc, rmin, rmax)
    except (TypeError, ValueError):
        return
    assert g.n_points <= ranges.size


GRID = _core.ScanGrid({"grid.half_extent": 3.0})
GRID.build(np.linspace(0.3, 4.0, 360), -2.3, 0.0128, 0.1, 30.0)

SETTING_KEYS = sorted(_core.default_settings("mppi"))
SETTING_VALUES = st.one_of(
    st.integers(-(2**65), 2**65), FLOATS, st.booleans(), st.none(), st.text(max_size=3)
)


@FAST
@given(
    kind=st.sampled_from(["dwa", "mppi", "log_mppi", "ddp", "x"]),
    overrides=st.dictionaries(
        st.sampled_from([*SETTING_KEYS, "bogus"]), SETTING_VALUES, max_size=3
    ),
    seed=st.integers(0, 2**64 - 1),
)
def test_fuzz_planner_settings(kind, overrides, seed):
    small = {"planner.samples": 8, "planner.nv": 3, "planner.nw": 3, "planner.max_extra": 2}
    small.update(overrides)
    try:
        p = _core.Planner(kind, small, seed)
    except (TypeError, ValueError, OverflowError, MemoryError):
        return
    best = np.empty((6, 5))
    try:
        v, w, *_ = p.plan(GRID, 2.0, 0.0, 0.5, 0.0, 0.5, 0.0, 1.0, np.full(5, 0.2), best)
    except ValueError:
        return  # max_speed 1.0 may be outside a fuzzed v_min/v_max
    assert np.isfinite([v, w]).all() and np.isfinite(best).all()


@settings(max_examples=900, deadline=None)
@given(
    kind=st.sampled_from(["dwa", "mppi", "log_mppi", "ddp"]),
    scalars=st.lists(st.one_of(FLOATS, st.floats(-3, 3)), min_size=7, max_size=7),
    dt=arrays(2, 70),
    noise=st.one_of(st.none(), arrays(3, 12)),
    extra=st.one_of(st.none(), arrays(2, 5)),
    best_shape=st.sampled_from([(6, 5), (5, 5), (6, 4), (21, 5)]),
    flip=st.booleans(),
)
def test_fuzz_plan_arguments(kind, scalars, dt, noise, extra, best_shape, flip):
    p = PLANNERS[kind]
    best = np.empty(best_shape)
    try:
        v, w, *_ = p.plan(GRID, *scalars, maybe_strided(dt, flip), best, noise=noise, extra=extra)
    except (TypeError, ValueError):
        return
    assert np.isfinite([v, w]).all() and np.isfinite(best).all()


PLANNERS = {k: _core.Planner(k, {"planner.samples": 8, "planner.nv": 3, "planner.nw": 3,
                                 "planner.max_extra": 3}, 1) for k in ["dwa", "mppi", "log_mppi", "ddp"]}  # fmt: skip


@FAST
@given(
    poses=arrays(2, 20), hx=FLOATS, hy=FLOATS, out_len=st.integers(0, 25),
    controls=arrays(3, 25), v0=st.floats(-3, 3),
)  # fmt: skip
def test_fuzz_collides_rollout_evaluate(poses, hx, hy, out_len, controls, v0):
    try:
        GRID.collides(poses, hx, hy, np.zeros(out_len, np.uint8))
    except (TypeError, ValueError):
        pass
    dt = np.full(5, 0.1)
    try:
        _core.rollout({}, controls, dt, v0, 0.0, 1.0, np.empty((6, 5)))
    except (TypeError, ValueError):
        pass
    K = controls.shape[0] if controls.ndim == 3 else 1
    try:
        _core.evaluate("ddp", {}, GRID, controls, dt, 1.0, 0.0, v0, 0.0, 0.0, 0.0, 1.0,
                       np.empty((K, 6, 5)), np.empty((K, 7)), np.empty(K, np.uint8), np.empty(K),
                       np.empty(K))  # fmt: skip
    except (TypeError, ValueError):
        pass


@settings(max_examples=150, deadline=None)
@given(T=FLOATS, N=st.integers(-5, 80), p=FLOATS, alpha=FLOATS)
def test_fuzz_schedules(T, N, p, alpha):
    for call in (
        lambda: _core.schedule_uniform(T, N),
        lambda: _core.schedule_ddp(T, N, p),
        lambda: _core.schedule_adp_decremental(T, N, p, alpha),
        lambda: _core.schedule_adp_incremental(T, N, p, alpha),
    ):
        try:
            dt = np.frombuffer(call())
        except ValueError:
            continue
        assert len(dt) == N and np.all(dt > 0) and np.isfinite(dt).all()
