"""The geometry of a BARN world in the Gazebo frame (metres), as the official benchmark defines it.

One place for every constant of the benchmark's layout, used by the world reader, the
simulation, the optimal-time computation and the drawings.  See REFERENCE "BARN benchmark".
"""

from __future__ import annotations

import numpy as np

GRID_SHAPE = (30, 30)
CELL = 0.15
"""Edge of one grid cell, and the spacing of obstacle and wall cylinders."""
CYLINDER_RADIUS = 0.075
CYLINDER_HEIGHT = 1.0

# Obstacle cylinder centres: x = X0 + CELL*row, y = Y0 + CELL*col.
OBSTACLE_X0 = -4.425
OBSTACLE_Y0 = 5.175
# The official A* path cells convert with a different offset (REFERENCE "Optimal time").
PATH_X0 = -4.575
PATH_Y0 = 5.075

START = (-2.25, 3.0, 1.57)
"""Start pose (x, y, yaw): facing +y."""
GOAL = (-2.25, 13.0)
SUCCESS_RADIUS = 1.0
TIMEOUT_S = 100.0
CLOCK_START_DISTANCE = 0.1
"""The episode clock starts once the robot has moved this far from its start."""
OT_SPEED = 2.0
"""Optimal time is the path length at this speed."""

# The containment corridor: rows of touching cylinders, as in the official worlds.
BACK_WALL_Y = 0.075
BACK_WALL_X = (-4.425, -0.075)
SIDE_WALL_X = (-4.425, -0.075)
SIDE_WALL_Y = (0.225, 5.025)


def obstacle_centres(grid: np.ndarray) -> np.ndarray:
    """Centres (n, 2) of the obstacle cylinders of a 30x30 occupancy grid (1 = obstacle)."""
    rows, cols = np.nonzero(np.asarray(grid) == 1)
    return np.stack([OBSTACLE_X0 + CELL * rows, OBSTACLE_Y0 + CELL * cols], axis=1).astype(
        np.float64
    )


def wall_centres() -> np.ndarray:
    """Centres (n, 2) of the containment-wall cylinders (back wall and the two side walls)."""
    nx = int(round((BACK_WALL_X[1] - BACK_WALL_X[0]) / CELL)) + 1
    ny = int(round((SIDE_WALL_Y[1] - SIDE_WALL_Y[0]) / CELL)) + 1
    back = np.stack([BACK_WALL_X[0] + CELL * np.arange(nx), np.full(nx, BACK_WALL_Y)], axis=1)
    sides = [
        np.stack([np.full(ny, x), SIDE_WALL_Y[0] + CELL * np.arange(ny)], axis=1)
        for x in SIDE_WALL_X
    ]
    return np.concatenate([back, *sides]).astype(np.float64)


def path_cells_to_xy(path: np.ndarray) -> np.ndarray:
    """Official path cells (n, 2) of (row, col) to points (n, 2) in metres."""
    path = np.asarray(path, dtype=np.float64)
    return np.stack([PATH_X0 + CELL * path[:, 0], PATH_Y0 + CELL * path[:, 1]], axis=1)
