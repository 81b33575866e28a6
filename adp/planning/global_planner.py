"""Global planning: the robot's occupancy map, inflation, A*, and the local goal along a path.

Thin typed wrappers over the C core (adp/csrc/astar.c, mapping.c): this module checks and converts the
arguments, allocates the output arrays and turns the core's results into numpy values.  Grids
are 2-D uint8, bool or int8 arrays indexed [row, col]; a non-zero cell is blocked.  The one
A* of the project: the BARN world generator and the navigation loop both plan through here.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from adp import _core

Cell = tuple[int, int]
InflationShape = Literal["disk", "square"]


def _grid(grid: np.ndarray, name: str = "grid") -> np.ndarray:
    """The grid as the core wants it; dtype, rank and contiguity are checked by the core itself
    so that every caller gets the same TypeError/ValueError."""
    if not isinstance(grid, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(grid).__name__}")
    return grid


def inflate(grid: np.ndarray, radius_cells: float, shape: InflationShape = "disk") -> np.ndarray:
    """Blocked cells grown by `radius_cells` (centre-to-centre distance, Euclidean for "disk",
    Chebyshev for "square"); returns a new uint8 array of 0/1."""
    grid = _grid(grid)
    if shape not in ("disk", "square"):
        raise ValueError(f"inflation shape must be 'disk' or 'square', got {shape!r}")
    out = np.empty(grid.shape if grid.ndim == 2 else (1, 1), dtype=np.uint8)
    _core.inflate(grid, float(radius_cells), shape == "square", out)
    return out


def radius_in_cells(radius_m: float, resolution: float) -> float:
    """An inflation radius in metres expressed in cells of `resolution` metres."""
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
    if not (math.isfinite(radius_m) and radius_m >= 0):
        raise ValueError(f"inflation radius must be >= 0 metres, got {radius_m!r}")
    return radius_m / resolution


def nearest_free(grid: np.ndarray, cell: Cell) -> Cell | None:
    """The free cell nearest to `cell` (Euclidean; ties to the smaller row, then column), or
    None when the grid has no free cell.  `cell` must lie inside the grid."""
    r, c = _cell(cell, "cell")
    found = _core.nearest_free(_grid(grid), (r, c))
    return None if found is None else (int(found[0]), int(found[1]))


def _cell(cell: Cell | np.ndarray, name: str) -> Cell:
    try:
        r, c = cell
        # operator.index refuses floats: a cell of 0.5 is a caller's bug, not cell 0
        return operator.index(r), operator.index(c)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a (row, col) pair of ints, got {cell!r}") from None


def plan(
    grid: np.ndarray,
    start: Cell,
    goal: Cell,
    *,
    inflation_cells: float = 0.0,
    inflation_shape: InflationShape = "disk",
    snap: bool = False,
    corner_cutting: bool = False,
) -> np.ndarray | None:
    """Shortest 8-connected path from `start` to `goal` on `grid`, as an (n, 2) int64 array of
    (row, col) cells, start and goal included; None when the goal is unreachable.

    The grid is inflated once by `inflation_cells` and then searched (octile heuristic, step
    costs 1 and sqrt 2, deterministic tie-breaking).  A diagonal step may pass a blocked
    orthogonal neighbour only with `corner_cutting` (the official BARN paths do; a robot should
    not).  A start or goal outside the grid always raises ValueError; a blocked one raises
    ValueError unless `snap`, which moves it to the nearest free cell of the inflated grid (the
    robot may well stand inside the inflation of a wall); the returned path then begins (or
    ends) at the snapped cell.
    """
    cost_path = plan_with_cost(
        grid,
        start,
        goal,
        inflation_cells=inflation_cells,
        inflation_shape=inflation_shape,
        snap=snap,
        corner_cutting=corner_cutting,
    )
    return None if cost_path is None else cost_path[0]


def plan_with_cost(
    grid: np.ndarray,
    start: Cell,
    goal: Cell,
    *,
    inflation_cells: float = 0.0,
    inflation_shape: InflationShape = "disk",
    snap: bool = False,
    corner_cutting: bool = False,
) -> tuple[np.ndarray, float] | None:
    """Like plan(), and also returns the path cost in cells (1 per straight, sqrt 2 per
    diagonal step)."""
    grid = _grid(grid)
    s, g = _cell(start, "start"), _cell(goal, "goal")
    # Inflating by 0 still runs: it checks the grid and turns any byte grid into 0/1 uint8.
    blocked = inflate(grid, inflation_cells, inflation_shape)
    if snap:
        s = _snap(blocked, s, "start")
        g = _snap(blocked, g, "goal")
    out = np.empty((blocked.shape[0] * blocked.shape[1], 2), dtype=np.int64)
    n, cost = _core.astar(blocked, s, g, corner_cutting, out)
    if n == 0:
        return None
    return out[:n].copy(), float(cost)


def _snap(blocked: np.ndarray, cell: Cell, name: str) -> Cell:
    rows, cols = blocked.shape
    r, c = cell
    if not (0 <= r < rows and 0 <= c < cols):
        raise ValueError(f"{name} cell {cell} is outside the grid of shape {blocked.shape}")
    if not blocked[r, c]:
        return cell
    found = _core.nearest_free(blocked, cell)
    if found is None:
        raise ValueError(f"cannot snap {name} cell {cell}: the grid has no free cell")
    return int(found[0]), int(found[1])


def lookahead_point(
    path_xy: np.ndarray, position: tuple[float, float], distance: float
) -> tuple[np.ndarray, float]:
    """The local goal: project `position` onto the polyline `path_xy` ((n, 2) metres), walk
    `distance` metres along it and return that point (2,) with its arc length from the start of
    the path.  Past the end the last point is returned."""
    pts = np.ascontiguousarray(path_xy, dtype=np.float64)
    out = np.empty(2, dtype=np.float64)
    x, y = position
    s = _core.path_lookahead(pts, (float(x), float(y)), float(distance), out)
    return out, float(s)


def path_length(path: np.ndarray) -> float:
    """Sum of segment lengths of an (n, 2) polyline (cells or metres)."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


@dataclass(frozen=True)
class MapSettings:
    """Geometry and sensor model of the robot's occupancy map (world frame, metres)."""

    x_min: float = -6.0
    """The map covers x in [x_min, x_max) and y in [y_min, y_max): the BARN field, its
    containment corridor, the open space up to the goal, and margins."""
    x_max: float = 1.5
    y_min: float = -0.5
    y_max: float = 14.0
    resolution: float = 0.05
    """Cell edge, metres."""
    max_range: float = 3.0
    """Beams are used up to this range; a longer reading marks free space up to it only."""
    l_free: float = -0.4
    """Log-odds added along a beam (free evidence)."""
    l_occ: float = 0.85
    """Log-odds added at a hit (occupied evidence)."""
    l_min: float = -2.0
    l_max: float = 3.5
    occupied_threshold: float = 0.0
    """A cell is an obstacle for the planner when its log-odds exceed this; unknown cells
    (log-odds 0) count as free, so the robot plans optimistically through unseen space."""

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "y_min", "y_max", "l_free", "l_occ", "l_min", "l_max"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"MapSettings.{name} must be finite, got {getattr(self, name)!r}")
        if not (self.x_max > self.x_min and self.y_max > self.y_min):
            raise ValueError(
                f"MapSettings bounds are empty: x [{self.x_min}, {self.x_max}), "
                f"y [{self.y_min}, {self.y_max})"
            )
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"MapSettings.resolution must be > 0, got {self.resolution!r}")
        if not self.max_range > 0:
            raise ValueError(f"MapSettings.max_range must be > 0, got {self.max_range!r}")
        if not (self.l_free < 0 < self.l_occ and self.l_min < 0 < self.l_max):
            raise ValueError("MapSettings needs l_free < 0 < l_occ and l_min < 0 < l_max")

    @property
    def shape(self) -> tuple[int, int]:
        """(cells along x, cells along y)."""
        return (
            math.ceil((self.x_max - self.x_min) / self.resolution - 1e-9),
            math.ceil((self.y_max - self.y_min) / self.resolution - 1e-9),
        )


class OccupancyMap:
    """What the robot knows: a log-odds grid built from its own laser scans.

    Cell [i, j] covers x in [x_min + i*res, x_min + (i+1)*res) and likewise y along j (rows
    along x, as in the BARN grids).  update() integrates one scan (C core, mapping.c);
    occupancy() gives the 0/1 uint8 grid that plan() searches.
    """

    def __init__(self, settings: MapSettings | None = None) -> None:
        self.settings = settings or MapSettings()
        self.logodds = np.zeros(self.settings.shape, dtype=np.float32)
        self._stamp = np.zeros(self.settings.shape, dtype=np.int32)
        self._scan_id = 0

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.logodds.fill(0.0)
        self._stamp.fill(0)
        self._scan_id = 0

    def update(
        self,
        ranges: np.ndarray,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        sensor_pose: tuple[float, float, float],
    ) -> int:
        """Integrate one scan taken from `sensor_pose` (x, y, yaw of the laser in the world);
        beam k points at yaw + angle_min + k*angle_increment.  Readings that are NaN or below
        range_min are ignored; readings at or above range_max (or inf) mean no return.
        Returns the number of cells changed."""
        if self._scan_id + 1 >= 1 << 30:  # stamps would overflow: restart the counter
            self._stamp.fill(0)
            self._scan_id = 0
        self._scan_id += 1
        s = self.settings
        x, y, yaw = sensor_pose
        return int(
            _core.map_update(
                self.logodds,
                self._stamp,
                self._scan_id,
                (s.x_min, s.y_min, s.resolution),
                (s.l_free, s.l_occ, s.l_min, s.l_max),
                s.max_range,
                ranges,
                float(angle_min),
                float(angle_increment),
                float(range_min),
                float(range_max),
                (float(x), float(y), float(yaw)),
            )
        )

    def occupancy(self) -> np.ndarray:
        """0/1 uint8 grid (1 = obstacle) for plan(); unknown cells are free."""
        return (self.logodds > self.settings.occupied_threshold).astype(np.uint8)

    def known(self) -> np.ndarray:
        """Boolean grid of the cells some beam has touched."""
        return self.logodds != 0.0

    def cell_of(self, x: float, y: float) -> Cell:
        """The cell holding point (x, y); may lie outside the grid."""
        s = self.settings
        return (
            int(math.floor((x - s.x_min) / s.resolution)),
            int(math.floor((y - s.y_min) / s.resolution)),
        )

    def cells_to_xy(self, cells: np.ndarray) -> np.ndarray:
        """Centres (n, 2) in metres of (n, 2) cells."""
        s = self.settings
        c = np.asarray(cells, dtype=np.float64)
        return np.stack(
            [s.x_min + (c[:, 0] + 0.5) * s.resolution, s.y_min + (c[:, 1] + 0.5) * s.resolution],
            axis=1,
        )

    def obstacle_centres(self, xy: tuple[float, float], radius: float) -> np.ndarray:
        """Centres (m, 2) of the obstacle cells (log-odds above the threshold) in the square
        window of half-side `radius` around xy: the cells from cell_of(xy - radius) to
        cell_of(xy + radius) inclusive, clipped to the map."""
        s = self.settings
        i0, j0 = self.cell_of(xy[0] - radius, xy[1] - radius)
        i1, j1 = self.cell_of(xy[0] + radius, xy[1] + radius)
        i0, j0 = max(i0, 0), max(j0, 0)
        i1, j1 = min(i1 + 1, s.shape[0]), min(j1 + 1, s.shape[1])
        if i0 >= i1 or j0 >= j1:
            return np.zeros((0, 2))
        occ = np.argwhere(self.logodds[i0:i1, j0:j1] > s.occupied_threshold)
        return self.cells_to_xy(occ + (i0, j0)) if len(occ) else np.zeros((0, 2))

    def plan(
        self, start_xy: tuple[float, float], goal_xy: tuple[float, float], inflation_m: float
    ) -> np.ndarray | None:
        """A path (n, 2) in metres (cell centres) from start to goal on what the robot has
        seen, obstacles inflated by `inflation_m`; start and goal snap to the nearest free cell
        (the robot may stand within the inflation of a wall).  None when no path exists.
        ValueError if start or goal lies outside the map."""
        cells = plan(
            self.occupancy(),
            self.cell_of(*start_xy),
            self.cell_of(*goal_xy),
            inflation_cells=radius_in_cells(inflation_m, self.settings.resolution),
            snap=True,
        )
        return None if cells is None else self.cells_to_xy(cells)
