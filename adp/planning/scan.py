"""Laser scans as the planners consume them, and the scan grid built from one.

A Scan holds ranges in the sensor frame; the ScanGrid (C core) turns it into endpoints in the
robot frame (the laser pose comes from GridSettings), buckets them into a local grid and
computes a Euclidean distance field, once per scan; every planner then reads the same grid."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adp import _core
from adp.planning.settings import GridSettings, grid_dict

# Hokuyo UST-10 as simulated on the Jackal (REFERENCE "Clearpath Jackal").
JACKAL_BEAMS = 720
JACKAL_FOV = 4.71238898  # 270 degrees
JACKAL_RANGE = (0.1, 30.0)


@dataclass(frozen=True)
class Scan:
    """One laser scan in the sensor frame."""

    ranges: np.ndarray
    """Ranges (m), one per beam, float64; beams outside [range_min, range_max] are no return."""
    angle_min: float = -JACKAL_FOV / 2
    """Angle of the first beam (rad)."""
    angle_increment: float = JACKAL_FOV / (JACKAL_BEAMS - 1)
    """Angle between consecutive beams (rad)."""
    range_min: float = JACKAL_RANGE[0]
    range_max: float = JACKAL_RANGE[1]

    def angles(self) -> np.ndarray:
        return self.angle_min + np.arange(len(self.ranges)) * self.angle_increment


class ScanGrid:
    """The scan grid: build once per scan, pass to any number of planners."""

    def __init__(self, settings: GridSettings | None = None) -> None:
        self.settings = settings or GridSettings()
        self.core = _core.ScanGrid(grid_dict(self.settings))

    def build(self, scan: Scan, reach: float = math.inf) -> ScanGrid:
        """Rebuild from a scan (ValueError on NaN/inf or empty ranges); returns self.

        reach: the distance field is computed only where points within this many metres of
        the base (in x and in y) fall, the rest when a reader needs it (a plan with a longer
        reach, distance_field(), collides()); default everywhere.  A planner builds its own
        grid with reach 0 and its plan extends the field to the plan's reach (Planner.reach)."""
        ranges = scan.ranges
        if not isinstance(ranges, np.ndarray):
            raise TypeError(
                f"Scan.ranges must be a numpy float64 array, got {type(ranges).__name__}"
            )
        self.core.build(
            ranges,
            float(scan.angle_min),
            float(scan.angle_increment),
            float(scan.range_min),
            float(scan.range_max),
            float(reach),
        )
        return self

    @property
    def build_ns(self) -> int:
        """Duration of the last build (ns, CLOCK_MONOTONIC)."""
        return int(self.core.build_ns)

    @property
    def n(self) -> int:
        return int(self.core.n)

    @property
    def origin(self) -> float:
        return float(self.core.origin)

    def distance_field(self) -> np.ndarray:
        """(n, n) metres from each cell centre to the nearest endpoint's cell centre; [iy, ix]."""
        out = np.empty((self.n, self.n))
        self.core.distance_field(out)
        return out

    def points(self) -> np.ndarray:
        """(m, 2) endpoints inside the grid (robot frame), sorted by cell."""
        return np.frombuffer(self.core.points(), dtype=np.float64).reshape(-1, 2).copy()

    def collides(self, poses: np.ndarray, half_length: float, half_width: float) -> np.ndarray:
        """Footprint check of (P, 3) poses (x, y, yaw) against the endpoints -> bool (P,)."""
        poses = np.ascontiguousarray(poses, dtype=np.float64)
        out = np.empty(len(poses), dtype=np.uint8)
        self.core.collides(poses, float(half_length), float(half_width), out)
        return out.astype(bool)
