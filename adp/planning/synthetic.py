"""Analytic laser scans of circular obstacles, for the demo and the tests (no simulator)."""

from __future__ import annotations

import numpy as np

from adp.planning.scan import JACKAL_BEAMS, JACKAL_FOV, JACKAL_RANGE, Scan


def circle_scan(
    circles: np.ndarray,
    sensor_pose: tuple[float, float, float] = (-0.065, 0.0, 0.0),
    beams: int = JACKAL_BEAMS,
    fov: float = JACKAL_FOV,
    range_max: float = JACKAL_RANGE[1],
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> Scan:
    """Ray-cast a scan from the sensor pose (robot frame) against circles (M, 3) of (x, y, r).

    Beams that hit nothing read range_max + 1 (no return)."""
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    sx, sy, syaw = sensor_pose
    angle_min = -fov / 2
    inc = fov / (beams - 1)
    a = angle_min + np.arange(beams) * inc + syaw
    d = np.stack([np.cos(a), np.sin(a)], axis=1)  # (B, 2)
    ranges = np.full(beams, np.inf)
    for cx, cy, r in circles:
        oc = np.array([sx - cx, sy - cy])
        b = d @ oc
        c = oc @ oc - r * r
        disc = b * b - c
        hit = disc >= 0
        t = -b - np.sqrt(np.where(hit, disc, 0.0))
        t = np.where(t < 0, -b + np.sqrt(np.where(hit, disc, 0.0)), t)  # sensor inside a circle
        ranges = np.where(hit & (t >= 0) & (t < ranges), t, ranges)
    if noise_std > 0:
        rng = rng or np.random.default_rng(0)
        ranges = ranges + rng.normal(0.0, noise_std, beams)
    ranges = np.where(np.isfinite(ranges), ranges, range_max + 1.0)
    return Scan(ranges=ranges, angle_min=angle_min, angle_increment=inc, range_max=range_max)


def random_circles(
    rng: np.random.Generator, count: int = 12, extent: float = 4.0, clearance: float = 0.5
) -> np.ndarray:
    """Random circles (count, 3) of (x, y, r) in front of and around the robot, each at least
    clearance metres from the base centre."""
    out: list[tuple[float, float, float]] = []
    while len(out) < count:
        x, y = rng.uniform(-1.0, extent), rng.uniform(-extent / 2, extent / 2)
        r = rng.uniform(0.075, 0.4)
        if np.hypot(x, y) > r + clearance:
            out.append((x, y, r))
    return np.array(out)
