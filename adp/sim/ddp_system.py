"""The standalone DDP/ADP navigation system: the DDP sampler inside a mode machine.

Modes (REFERENCE "Planners"): NORMAL plans at full speed; LOW_SPEED lowers the speed limit and
adds slow straight samples when the corridor ahead is tight or few samples are collision-free;
BRAKE stops for one cycle when no sample is collision-free; RECOVERY adds slow turning samples,
or rotates in place toward the local goal when even those all collide; BACKWARD backs up at
-0.1 m/s until the front is clear.  The switches read only what the robot senses: the scan
(front clearance), the planner's feasible count, and its own odometry (stuck detection).  The
schedule each plan uses is whatever the caller passes (DDP's fixed one, or ADP's policy's).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np

from adp.planning.planners import Planner, PlanResult
from adp.sim.navigation import Situation


class Mode(Enum):
    NORMAL = "normal"
    LOW_SPEED = "low_speed"
    BRAKE = "brake"
    RECOVERY = "recovery"
    BACKWARD = "backward"


@dataclass(frozen=True)
class DDPSystemSettings:
    """Thresholds of the mode machine."""

    low_speed: float = 0.5
    """Speed limit (m/s) in LOW_SPEED and RECOVERY."""
    low_clearance: float = 0.5
    """LOW_SPEED when the corridor ahead of the bumper is shorter than this (m)."""
    low_feasible_fraction: float = 0.1
    """LOW_SPEED when fewer samples than this fraction are collision-free."""
    corridor_margin: float = 0.05
    """The front corridor is the footprint width plus this margin on each side (m)."""
    stuck_window: float = 3.0
    """Stuck when the robot moved less than stuck_distance over this many seconds."""
    stuck_distance: float = 0.15
    backward_speed: float = -0.1
    backward_clearance: float = 0.15
    """BACKWARD ends once the corridor ahead is at least this long (m) ..."""
    backward_max: float = 2.0
    """... or after this many seconds."""
    blocked_clearance: float = 0.05
    """A corridor shorter than this (m) means the front is blocked: back up."""
    recovery_max: float = 3.0
    """RECOVERY ends after this many seconds, or once the robot faces the local goal."""
    recovery_heading: float = 0.5
    """Facing the local goal means within this angle (rad)."""
    rotate_speed: float = 1.0
    """Angular speed (rad/s) of the rotate-in-place recovery."""


def _slow_straight() -> np.ndarray:
    v = np.linspace(0.05, 0.4, 8)
    return np.stack([v, np.zeros_like(v), np.full_like(v, 0.02), np.full_like(v, 0.05)], axis=1)


def _slow_turning() -> np.ndarray:
    rows = [
        (v, s * w, 0.02, 0.05)
        for v in (0.0, 0.1, 0.2)
        for w in (0.5, 1.0, 1.5, 2.0)
        for s in (1, -1)
    ]
    return np.array(rows, dtype=np.float64)


SLOW_STRAIGHT = _slow_straight()
SLOW_TURNING = _slow_turning()
HALF_LENGTH, HALF_WIDTH = 0.254, 0.215


class DDPSystem:
    """The mode machine around a DDP-sampler planner (a ``Controller``)."""

    def __init__(self, planner: Planner, settings: DDPSystemSettings | None = None) -> None:
        self.planner = planner
        self.settings = settings or DDPSystemSettings()
        self.mode = Mode.NORMAL
        self.mode_since = 0.0
        self.history: deque[tuple[float, float, float]] = deque()
        self.mode_counts: dict[Mode, int] = {m: 0 for m in Mode}

    def reset(self, seed: int) -> None:
        self.planner.reset(seed)
        self.mode = Mode.NORMAL
        self.mode_since = 0.0
        self.history.clear()
        self.mode_counts = {m: 0 for m in Mode}

    def _enter(self, mode: Mode, t: float) -> None:
        if mode is not self.mode:
            self.mode = mode
            self.mode_since = t

    def front_clearance(self, s: Situation) -> float:
        """Free length (m) of the corridor ahead of the front bumper, from the scan."""
        sc = s.scan
        ang = sc.angles()
        r = sc.ranges
        ok = (r > sc.range_min) & (r < sc.range_max)
        sx = self.planner.config.grid.sensor_x
        x = sx + r[ok] * np.cos(ang[ok])
        y = r[ok] * np.sin(ang[ok])
        band = (np.abs(y) <= HALF_WIDTH + self.settings.corridor_margin) & (x > 0)
        if not np.any(band):
            return math.inf
        return float(np.min(x[band]) - HALF_LENGTH)

    def stuck(self, s: Situation) -> bool:
        st = self.settings
        h = self.history
        h.append((s.t, s.pose[0], s.pose[1]))
        while len(h) > 1 and s.t - h[1][0] >= st.stuck_window:
            h.popleft()
        t0, x0, y0 = h[0]
        return (
            s.t - t0 >= st.stuck_window
            and math.hypot(s.pose[0] - x0, s.pose[1] - y0) < st.stuck_distance
        )

    def command(self, s: Situation) -> tuple[float, float, PlanResult]:
        st = self.settings
        front = self.front_clearance(s)
        stuck = self.stuck(s)
        t = s.t
        low = min(st.low_speed, s.max_speed)
        if self.mode is Mode.BACKWARD:
            if front >= st.backward_clearance or t - self.mode_since >= st.backward_max:
                self._enter(Mode.RECOVERY, t)
        elif self.mode is Mode.RECOVERY:
            facing = abs(math.atan2(s.goal[1], s.goal[0])) <= st.recovery_heading
            if (facing and front > st.low_clearance) or t - self.mode_since >= st.recovery_max:
                self._enter(Mode.NORMAL, t)
                self.history.clear()
        elif self.mode is Mode.BRAKE:
            self._enter(Mode.RECOVERY, t)
        elif stuck:
            self._enter(Mode.BACKWARD if front < st.blocked_clearance else Mode.RECOVERY, t)
            self.history.clear()
        if self.mode is Mode.BACKWARD:
            r = self._plan(s, low, None)
            return self._done(st.backward_speed, 0.0, r)
        if self.mode is Mode.RECOVERY:
            r = self._plan(s, low, SLOW_TURNING)
            if r.n_feasible == 0:
                if front < st.blocked_clearance:
                    self._enter(Mode.BACKWARD, t)
                    return self._done(st.backward_speed, 0.0, r)
                turn = math.copysign(st.rotate_speed, math.atan2(s.goal[1], s.goal[0]))
                return self._done(0.0, turn, r)
            return self._done(r.v, r.w, r)
        # NORMAL or LOW_SPEED: decide from the corridor, then from the feasible count.
        if front < st.low_clearance:
            self._enter(Mode.LOW_SPEED, t)
            r = self._plan(s, low, SLOW_STRAIGHT)
        else:
            r = self._plan(s, s.max_speed, None)
            if r.n_feasible < st.low_feasible_fraction * r.n_samples:
                self._enter(Mode.LOW_SPEED, t)
                r = self._plan(s, low, SLOW_STRAIGHT)
            else:
                self._enter(Mode.NORMAL, t)
        if r.n_feasible == 0:
            self._enter(Mode.BRAKE, t)
            return self._done(0.0, 0.0, r)
        return self._done(r.v, r.w, r)

    def _plan(self, s: Situation, max_speed: float, extra: np.ndarray | None) -> PlanResult:
        return self.planner.plan(
            s.scan, s.goal, s.state, s.dts, max_speed=max_speed, prev_cmd=s.prev_cmd, extra=extra
        )

    def _done(self, v: float, w: float, r: PlanResult) -> tuple[float, float, PlanResult]:
        self.mode_counts[self.mode] += 1
        return v, w, r
