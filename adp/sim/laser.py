"""The simulated laser (Hokuyo UST-10 as BARN simulates it) and a numpy twin of the C ray caster.

Rays are cast exactly against the world's cylinder circles in the laser plane by
adp._core.RayIndex (C: a scan sweeps the circles over the beams; single rays walk a uniform
grid; both give the same distances).  Conventions of a scan:

- beam i points at heading + ANGLES[i], 720 beams from -2.35619 to +2.35619 rad inclusive;
- a beam that meets nothing within RANGE_MAX reads exactly RANGE_MAX (no noise is added);
- a hit gets Gaussian noise (sigma NOISE_SIGMA, from the caller's seeded numpy Generator) and is
  then clipped to [RANGE_MIN, RANGE_MAX]; so a hit closer than RANGE_MIN (only possible when
  the robot already touches an obstacle) reads RANGE_MIN: the obstacle is never hidden.
"""

from __future__ import annotations

import numpy as np

from adp._core import RayIndex, noisy_ranges
from adp.worlds import geometry

N_BEAMS = 720
ANGLE_MIN = -2.35619
ANGLE_MAX = 2.35619
RANGE_MIN = 0.1
RANGE_MAX = 30.0
NOISE_SIGMA = 0.001
ANGLES = np.linspace(ANGLE_MIN, ANGLE_MAX, N_BEAMS)
"""Beam angles relative to the robot's heading (rad), float64 (720,)."""


class Laser:
    """Casts noisy 720-beam scans against one world's cylinders."""

    def __init__(self, centres: np.ndarray, radius: float = geometry.CYLINDER_RADIUS) -> None:
        self.index = RayIndex(np.ascontiguousarray(centres, dtype=np.float64), float(radius))
        self._exact = np.empty(N_BEAMS)

    def scan(self, x: float, y: float, heading: float, rng: np.random.Generator) -> np.ndarray:
        """A new float64 (720,) scan following the conventions of this module."""
        d = self._exact
        hits = self.index.cast(x, y, heading, ANGLES, d, RANGE_MAX)
        ranges = np.empty(N_BEAMS)
        noisy_ranges(d, rng.normal(0.0, NOISE_SIGMA, hits), RANGE_MIN, RANGE_MAX, ranges)
        return ranges


def cast_reference(
    centres: np.ndarray, radius: float, x: float, y: float, angles: np.ndarray, max_range: float
) -> np.ndarray:
    """Slow exact twin of RayIndex.cast (heading folded into `angles`): brute force over all circles."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    a = np.asarray(angles, dtype=np.float64)
    out = np.full(a.shape, np.inf)
    if len(c) == 0:
        return out
    d = np.stack([np.cos(a), np.sin(a)], axis=1)  # (k, 2)
    f = np.array([x, y]) - c  # (n, 2)
    b = d @ f.T  # (k, n)
    cc = (f * f).sum(axis=1) - radius * radius  # (n,)
    disc = b * b - cc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where((disc >= 0) & (b < 0), cc / (-b + np.sqrt(np.maximum(disc, 0.0))), np.inf)
    t = np.where(cc[None, :] <= 0, 0.0, t)
    best = t.min(axis=1)
    out[best <= max_range] = best[best <= max_range]
    return out
