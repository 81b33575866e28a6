"""The Jackal's differential-drive controller, as its ROS controller behaves (REFERENCE "Clearpath Jackal").

A commanded (v, w) is held for at most COMMAND_TIMEOUT_S, is clipped to the speed limits, and the
controller's output moves towards it no faster than the acceleration limits allow; the output is
turned into left/right wheel speeds for a track widened by the wheel-separation multiplier (the
skid-steer Jackal slips sideways when it turns, and the ROS controller compensates this way).
Pure Python with no pybullet, so it is tested on its own; the simulation calls `update` once per
physics step and sends the wheel speeds as velocity targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MAX_V = 2.0
"""Linear speed limit (m/s)."""
MAX_ACC_V = 20.0
"""Linear acceleration limit (m/s^2)."""
MAX_W = 4.0
"""Angular speed limit (rad/s)."""
MAX_ACC_W = 25.0
"""Angular acceleration limit (rad/s^2)."""
COMMAND_TIMEOUT_S = 0.25
"""A command older than this (simulated seconds) is replaced by a stop."""
WHEEL_RADIUS = 0.098
TRACK = 0.37559
"""Distance between the left and right wheel centres (m)."""
WHEEL_SEPARATION_MULTIPLIER = 1.5


@dataclass
class DriveState:
    """What the controller remembers between physics steps."""

    target_v: float = 0.0
    target_w: float = 0.0
    command_age: float = math.inf
    """Simulated seconds since the last command; inf before the first one."""
    v: float = 0.0
    """Limited linear speed the controller outputs now (m/s)."""
    w: float = 0.0
    """Limited angular speed the controller outputs now (rad/s)."""


def _approach(current: float, target: float, max_delta: float) -> float:
    return current + max(-max_delta, min(max_delta, target - current))


class DiffDrive:
    """Speed- and acceleration-limited differential drive with a command timeout."""

    def __init__(self) -> None:
        self.state = DriveState()

    def reset(self) -> None:
        """Forget every command and stand still."""
        self.state = DriveState()

    def command(self, v: float, w: float) -> None:
        """Set a new target (m/s, rad/s); clipped to the speed limits. NaN/inf raise ValueError."""
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f"command (v, w) must be finite, got ({v!r}, {w!r})")
        self.state.target_v = max(-MAX_V, min(MAX_V, float(v)))
        self.state.target_w = max(-MAX_W, min(MAX_W, float(w)))
        self.state.command_age = 0.0

    def update(self, dt: float) -> tuple[float, float]:
        """Advance by dt seconds; return (left, right) wheel speeds in rad/s."""
        s = self.state
        if s.command_age >= COMMAND_TIMEOUT_S - 1e-9:  # tolerate the float sum of dt steps
            tv, tw = 0.0, 0.0
        else:
            tv, tw = s.target_v, s.target_w
        s.v = _approach(s.v, tv, MAX_ACC_V * dt)
        s.w = _approach(s.w, tw, MAX_ACC_W * dt)
        s.command_age += dt
        return wheel_speeds(s.v, s.w)


def wheel_speeds(v: float, w: float) -> tuple[float, float]:
    """(left, right) wheel angular speeds (rad/s) for body speeds v (m/s) and w (rad/s)."""
    half = 0.5 * WHEEL_SEPARATION_MULTIPLIER * TRACK
    return (v - w * half) / WHEEL_RADIUS, (v + w * half) / WHEEL_RADIUS
