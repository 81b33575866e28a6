"""Collision of the robot: pybullet contacts (the truth) and a cheap geometric pre-check.

A collision is any contact between the robot and a body other than the ground.  pybullet fills
its contact list during stepSimulation, so `touching` reports the contacts of the last physics
step.  Bullet finds a step's contacts at the poses the step starts from, before it moves the
bodies, and keeps contact points only for shapes closer than its contact threshold (0.02 m):
so when no obstacle comes within SCREEN_RADIUS of the base at the start of a step
(RayIndex.clear, a fraction of the cost of reading the list), the list after that step holds
nothing but the ground and need not be read.  `outline_hits` tests the robot's outline seen
from above (a rectangle covering chassis and wheels) against the cylinder circles; it is
conservative by at most the wheel corners and is meant for quick screening, e.g. of start
poses, not as the episode's verdict.
"""

from __future__ import annotations

import math

import numpy as np

from adp.sim.bullet import pybullet as p
from adp.sim.jackal import BOUND_RADIUS, OUTLINE_HALF
from adp.worlds import geometry

SCREEN_RADIUS = BOUND_RADIUS + 0.1
"""Obstacles farther than this from the base at the start of a step (m) are not in its contact
list: the robot's bounding radius plus five times Bullet's contact threshold, whatever the
physics rate."""


def touching(client: int, robot: int, ground: int) -> bool:
    """True if the robot touched any body but `ground` in the last physics step."""
    for c in p.getContactPoints(bodyA=robot, physicsClientId=client):
        if c[2] != ground:
            return True
    return False


def outline_hits(
    pose: tuple[float, float, float],
    centres: np.ndarray,
    radius: float = geometry.CYLINDER_RADIUS,
    half: tuple[float, float] = OUTLINE_HALF,
) -> bool:
    """True if the robot's rectangle outline at pose (x, y, yaw) meets any circle."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    x, y, yaw = pose
    cs, sn = math.cos(yaw), math.sin(yaw)
    dx, dy = c[:, 0] - x, c[:, 1] - y
    # circle centres in the robot frame, then the distance to the rectangle
    lx = np.abs(cs * dx + sn * dy) - half[0]
    ly = np.abs(-sn * dx + cs * dy) - half[1]
    d2 = np.maximum(lx, 0.0) ** 2 + np.maximum(ly, 0.0) ** 2
    return bool((d2 <= radius * radius).any())
