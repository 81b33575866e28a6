"""Optimal time (OT) of a BARN world, the time scale of the benchmark's score.

REFERENCE "Optimal time": the path cells convert to metres with geometry.path_cells_to_xy, the
start (-2.25, 3) is prepended and the goal (-2.25, 13) appended, L is the sum of the segment
lengths, and OT = L / 2 m/s.  A world without a path file is planned the generator's way
(dilation 2, A*, corner cutting) between fixed ends: the free cells of columns 0 and 29
nearest row 15.5 -- the row of the start and goal x = -2.25 in path coordinates -- taking the
nearest connected pair.
"""

from __future__ import annotations

import numpy as np

from adp.errors import WorldError
from adp.worlds import geometry
from adp.worlds.generator import dilated, plan_path
from adp.worlds.layout import World

CENTRE_ROW = round((geometry.START[0] - geometry.PATH_X0) / geometry.CELL, 6)
"""15.5: the start's and the goal's x in path-cell rows (rounded, so that rows 15 and 16 tie
exactly and the tie goes to the smaller row)."""


def path_length_m(path: np.ndarray) -> float:
    """L of REFERENCE: start, the path's points, goal, in metres."""
    pts = np.concatenate(
        [[geometry.START[:2]], geometry.path_cells_to_xy(path), [geometry.GOAL]], axis=0
    )
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def optimal_time(path: np.ndarray) -> float:
    """OT in seconds of an official-form path."""
    return path_length_m(path) / geometry.OT_SPEED


def plan_world_path(grid: np.ndarray) -> np.ndarray | None:
    """A deterministic official-form path for a grid without a path file (see the module
    docstring), or None when column 0 and column 29 are not connected."""
    free = dilated(grid) == 0
    last = geometry.GRID_SHAPE[1] - 1
    starts = sorted(np.flatnonzero(free[:, 0]), key=lambda r: (abs(r - CENTRE_ROW), r))
    goals = sorted(np.flatnonzero(free[:, last]), key=lambda r: (abs(r - CENTRE_ROW), r))
    pairs = sorted(
        ((s, g) for s in starts for g in goals),
        key=lambda sg: (abs(sg[0] - CENTRE_ROW) + abs(sg[1] - CENTRE_ROW), sg[0], sg[1]),
    )
    for s, g in pairs:
        path = plan_path(grid, int(s), int(g))
        if path is not None:
            return path
    return None


def world_path(world: World) -> np.ndarray:
    """The world's path file, or its planned path; WorldError when it has neither."""
    if world.path is not None:
        return world.path
    path = plan_world_path(world.grid)
    if path is None:
        raise WorldError(
            f"{world.directory}/grid_files/grid_{world.id}.npy: no free path from column 0 "
            "to column 29"
        )
    return path


def world_optimal_time(world: World) -> float:
    """OT of a world, from its path file or, without one, its planned path."""
    return optimal_time(world_path(world))
