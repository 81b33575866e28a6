"""Action modes: how a normalised action in [-1, 1]^k becomes the dynamics schedule of a plan.

REFERENCE "Dynamics schedules": the action is mapped affinely onto each parameter's range.
Continuous parameters are then rounded to 1e-4 (and N to an integer) so that a schedule such
as DDP's (T = 2, N = 20, p = 1.7, alpha = 0) is reached exactly by a float32 policy output,
which makes ADP with a policy that outputs the DDP schedule reproduce DDP bit for bit.

- ``fixed``: (dt, checks per step) -> a uniform schedule over the horizon, and the collision
  checking density (the second fidelity knob).
- ``decremental``: (T, N, p, alpha) -> ADP knots t_i = alpha (i/N) T + (1 - alpha) (i/N)^p T.
- ``incremental``: the same parameters, the interval sequence reversed.
- ``unconstrained``: one dt per step, rescaled when their sum exceeds the horizon cap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adp.config.schema import ActionsConfig
from adp.planning import schedules

MODES = ("fixed", "decremental", "incremental", "unconstrained")
QUANTUM = 1e4
"""Continuous schedule parameters are rounded to 1/QUANTUM."""


@dataclass(frozen=True)
class ScheduleChoice:
    """The schedule one action selects."""

    dts: np.ndarray
    """Integration intervals dt_1..dt_N (s)."""
    checks_per_step: int | None
    """Collision checks per rollout step (1 = at the knots only); None: the planner's own
    setting (only the fixed mode chooses it)."""
    params: tuple[float, ...]
    """The mode's parameters: fixed (dt, checks), dec/inc (T, N, p, alpha), unc the dt list."""


def _map(a: float, lo: float, hi: float) -> float:
    a = min(1.0, max(-1.0, float(a)))
    v = lo + (a + 1.0) * 0.5 * (hi - lo)
    return min(hi, max(lo, round(v * QUANTUM) / QUANTUM))


def _unmap(v: float, lo: float, hi: float) -> float:
    if hi == lo:
        return 0.0
    return float(np.clip(2.0 * (v - lo) / (hi - lo) - 1.0, -1.0, 1.0))


class ActionMapping:
    """One action mode over the ranges of an ``ActionsConfig``."""

    def __init__(self, mode: str, ranges: ActionsConfig | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"action mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode = mode
        self.ranges = ranges or ActionsConfig()
        self._last: tuple[bytes, ScheduleChoice] | None = None
        """The last action (as float64 bytes) and its schedule: a fixed-schedule method, or
        a policy that holds its action, asks for the same one decision after decision."""

    @property
    def dim(self) -> int:
        if self.mode == "fixed":
            return 2
        if self.mode == "unconstrained":
            return self.ranges.unconstrained.steps
        return 4

    def schedule(self, action: np.ndarray) -> ScheduleChoice:
        """The schedule of a normalised action (values outside [-1, 1] are clipped)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (self.dim,):
            raise ValueError(f"{self.mode} action must have {self.dim} values, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        key = a.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        choice = self._schedule(a)
        choice.dts.flags.writeable = False  # shared by every decision with this action
        self._last = (key, choice)
        return choice

    def _schedule(self, a: np.ndarray) -> ScheduleChoice:
        if self.mode == "fixed":
            f = self.ranges.fixed
            dt = _map(a[0], *f.dt)
            checks = int(round(_map(a[1], *f.checks_per_step)))
            n = max(1, min(schedules.MAX_STEPS, int(round(f.horizon / dt))))
            return ScheduleChoice(schedules.uniform(n * dt, n), checks, (dt, float(checks)))
        if self.mode == "unconstrained":
            u = self.ranges.unconstrained
            dts = np.array([_map(x, *u.dt) for x in a])
            total = float(dts.sum())
            if total > u.max_total:
                dts = dts * (u.max_total / total)
            return ScheduleChoice(schedules.unconstrained(dts), None, tuple(float(x) for x in dts))
        s = self.ranges.schedule
        T = _map(a[0], *s.T)
        N = int(round(_map(a[1], *s.N)))
        p = _map(a[2], *s.p)
        alpha = _map(a[3], *s.alpha)
        fn = schedules.adp_decremental if self.mode == "decremental" else schedules.adp_incremental
        return ScheduleChoice(fn(T, N, p, alpha), None, (T, float(N), p, alpha))

    def initial_action(self) -> np.ndarray:
        """The normalised action of the configured initial schedule (the DDP schedule)."""
        if self.mode == "fixed":
            f = self.ranges.fixed
            return np.array(
                [_unmap(f.initial_dt, *f.dt), _unmap(f.initial_checks_per_step, *f.checks_per_step)]
            )
        if self.mode == "unconstrained":
            # The DDP intervals, one per step, as close as the dt range allows.
            u = self.ranges.unconstrained
            i = self.ranges.schedule.initial
            dts = schedules.ddp(i.T, u.steps, i.p)
            return np.array([_unmap(d, *u.dt) for d in dts])
        s, i = self.ranges.schedule, self.ranges.schedule.initial
        return np.array(
            [_unmap(i.T, *s.T), _unmap(i.N, *s.N), _unmap(i.p, *s.p), _unmap(i.alpha, *s.alpha)]
        )
