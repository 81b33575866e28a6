"""Dynamics schedules: the integration intervals dt_1..dt_N of one rollout horizon
(REFERENCE "Dynamics schedules").  Thin wrappers over the C core, which validates the
parameters and raises ValueError naming the bad one."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from adp import _core

MAX_STEPS: int = _core.MAX_STEPS


def _array(raw: bytes) -> np.ndarray:
    return np.frombuffer(raw, dtype=np.float64).copy()


def uniform(T: float, N: int) -> np.ndarray:
    """N equal intervals summing to T."""
    return _array(_core.schedule_uniform(float(T), _int(N, "N")))


def ddp(T: float, N: int, p: float) -> np.ndarray:
    """DDP: dt_i = ((i/N)^p - ((i-1)/N)^p) T (paper baseline T=2, N=20, p=1.7)."""
    return _array(_core.schedule_ddp(float(T), _int(N, "N"), float(p)))


def adp_decremental(T: float, N: int, p: float, alpha: float) -> np.ndarray:
    """ADP decremental: knots t_i = alpha (i/N) T + (1 - alpha) (i/N)^p T."""
    return _array(_core.schedule_adp_decremental(float(T), _int(N, "N"), float(p), float(alpha)))


def adp_incremental(T: float, N: int, p: float, alpha: float) -> np.ndarray:
    """ADP incremental: the decremental sequence reversed."""
    return _array(_core.schedule_adp_incremental(float(T), _int(N, "N"), float(p), float(alpha)))


def unconstrained(dts: Sequence[float] | np.ndarray) -> np.ndarray:
    """ADP unconstrained: an explicit list of intervals, validated (1..64 values, each > 0)."""
    arr = np.ascontiguousarray(dts, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"dts must be one-dimensional, got shape {arr.shape}")
    _core.schedule_check(arr)
    return arr.copy()


def _int(n: int, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer):
        raise TypeError(f"{name} must be an int, got {n!r}")
    if not -(2**31) <= int(n) < 2**31:
        raise ValueError(f"{name} must be in 1..{MAX_STEPS}, got {n}")
    return int(n)
