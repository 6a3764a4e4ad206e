"""A* over an 8-connected, cost-aware grid.

Moving into cell ``n`` costs ``step * weight[n]``, with ``step`` 1 for a side move and
``diagonal_cost`` (default sqrt 2, the octile metric) for a diagonal one; impassable cells
weigh ``inf``. The heuristic is the octile distance times the smallest weight, which never
overestimates, so the cost found is optimal. Diagonal moves may not squeeze between two
impassable side neighbours unless ``corner_cutting`` is on. With ``diagonal_cost=1`` and
corner cutting the cost model is pyastar2d's, which the benchmark uses to compare the two.

The search is compiled with numba (cached on disk after the first call).
Reference: Hart, Nilsson, Raphael (1968); PythonRobotics ``a_star.py`` for the layout (but an
unreachable goal returns None here, never a one-point path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from navigation.costmap import CostMap

SQRT2 = math.sqrt(2.0)


class PlanError(ValueError):
    """Start or goal is unusable (outside the map, or in an obstacle beyond the snap radius)."""


@dataclass(frozen=True)
class Path:
    """A planned path.

    Attributes:
        cells: (N, 2) int (row, col), start first.
        points_xy_m: (N, 2) map-frame cell centres.
        cost: Summed move cost under the planner's cost model.
    """

    cells: NDArray[np.int64]
    points_xy_m: NDArray[np.float64]
    cost: float

    @property
    def length_m(self) -> float:
        """Euclidean length of the polyline."""
        return polyline_length(self.points_xy_m)


def polyline_length(points: NDArray[np.floating]) -> float:
    """Sum of segment lengths of an (N, 2) polyline."""
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


@njit(cache=True, inline="always")
def _push(keys: NDArray[np.float32], vals: NDArray[np.int32], size: int, key: float,
          val: int) -> int:
    """Binary-heap insert into parallel arrays; returns the new size."""
    i = size
    while i > 0:
        up = (i - 1) >> 1
        if keys[up] <= key:
            break
        keys[i] = keys[up]
        vals[i] = vals[up]
        i = up
    keys[i] = key
    vals[i] = val
    return size + 1


@njit(cache=True, inline="always")
def _pop(keys: NDArray[np.float32], vals: NDArray[np.int32], size: int) -> tuple[int, int]:
    """Binary-heap remove-min; returns (value, new size)."""
    top = vals[0]
    size -= 1
    key, val = keys[size], vals[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] >= key:
            break
        keys[i] = keys[child]
        vals[i] = vals[child]
        i = child
    keys[i] = key
    vals[i] = val
    return top, size


@njit(cache=True)
def _search(weights: NDArray[np.float32], rows: int, cols: int, start: int, goal: int,
            diagonal_cost: float, corner_cutting: bool, w_min: float
            ) -> tuple[NDArray[np.int32], float]:
    """A* on a grid padded with one ring of inf cells, so neighbours need no bounds checks.

    Costs, keys and indexes are 32-bit like pyastar2d's (less memory traffic; costs of house
    paths, a few hundred, keep about 1e-5 relative precision).
    """
    n = rows * cols
    g = np.full(n, np.inf, dtype=np.float32)
    parent = np.full(n, -1, dtype=np.int32)
    closed = np.zeros(n, dtype=np.bool_)
    gr, gc = goal // cols, goal % cols
    keys = np.empty(8 * n + 1, dtype=np.float32)
    vals = np.empty(8 * n + 1, dtype=np.int32)
    size = _push(keys, vals, 0, 0.0, start)
    g[start] = 0.0
    # Side moves first (0..3), then diagonals (4..7) with their two side cells.
    off = (-cols, cols, -1, 1, -cols - 1, -cols + 1, cols - 1, cols + 1)
    side_a = (0, 0, 0, 0, -cols, -cols, cols, cols)
    side_b = (0, 0, 0, 0, -1, 1, -1, 1)
    while size > 0:
        cur, size = _pop(keys, vals, size)
        if closed[cur]:
            continue
        if cur == goal:
            break
        closed[cur] = True
        g_cur = g[cur]
        for k in range(8):
            nb = cur + off[k]
            wn = weights[nb]
            if not wn < np.inf or closed[nb]:
                continue
            if k >= 4:
                if not corner_cutting and not (weights[cur + side_a[k]] < np.inf
                                               and weights[cur + side_b[k]] < np.inf):
                    continue
                cand = g_cur + diagonal_cost * wn
            else:
                cand = g_cur + wn
            if cand < g[nb]:
                g[nb] = cand
                parent[nb] = cur
                ar, ac = abs(nb // cols - gr), abs(nb % cols - gc)
                h = w_min * (max(ar, ac) + (diagonal_cost - 1.0) * min(ar, ac))
                size = _push(keys, vals, size, cand + h, nb)
    return parent, g[goal]


@njit(cache=True)
def _trace(parent: NDArray[np.int32], start: int, goal: int, cols: int) -> NDArray[np.int64]:
    """Cells (row, col) from start to goal, unpadded."""
    n = 1
    cur = goal
    while cur != start:
        cur = parent[cur]
        n += 1
    out = np.empty((n, 2), dtype=np.int64)
    cur = goal
    for i in range(n - 1, -1, -1):
        out[i, 0] = cur // cols - 1
        out[i, 1] = cur % cols - 1
        cur = parent[cur]
    return out


class GridPlanner:
    """A* over one weight grid, prepared once and queried many times.

    Args:
        weights: (rows, cols) float32 weights >= 1, inf where impassable.
        diagonal_cost: Step length of a diagonal move (1 <= it <= 2).
        corner_cutting: Allow diagonal moves between two impassable side cells.

    Raises:
        ValueError: On weights under 1 or a diagonal cost outside [1, 2].
    """

    def __init__(self, weights: NDArray[np.float32], diagonal_cost: float = SQRT2,
                 corner_cutting: bool = False) -> None:
        w = np.asarray(weights, dtype=np.float32)
        if w.ndim != 2:
            raise ValueError(f"weights must be 2D, got shape {w.shape}")
        if not 1.0 <= diagonal_cost <= 2.0:
            raise ValueError(f"diagonal_cost must be in [1, 2], got {diagonal_cost}")
        w_min = float(w.min())  # inf only where everything is impassable
        if w_min < 1.0 or np.isnan(w_min):
            raise ValueError(f"weights must be >= 1 (the heuristic assumes it), got {w_min}")
        self.shape = (int(w.shape[0]), int(w.shape[1]))
        self.diagonal_cost = float(diagonal_cost)
        self.corner_cutting = bool(corner_cutting)
        self._w_min = w_min
        padded = np.full((w.shape[0] + 2, w.shape[1] + 2), np.inf, dtype=np.float32)
        padded[1:-1, 1:-1] = w
        self._flat = padded.reshape(-1)
        self._cols = w.shape[1] + 2

    def plan(self, start: tuple[int, int], goal: tuple[int, int]
             ) -> tuple[NDArray[np.int64], float] | None:
        """Optimal path between two cells.

        Returns:
            ((N, 2) cells from start to goal, cost), or None when the goal cannot be reached
            (or either end is impassable).

        Raises:
            ValueError: If a cell is outside the grid.
        """
        rows, cols = self.shape
        for name, (r, c) in (("start", start), ("goal", goal)):
            if not (0 <= r < rows and 0 <= c < cols):
                raise ValueError(f"{name} cell {(r, c)} is outside the {rows}x{cols} grid")
        pc = self._cols
        s, t = (start[0] + 1) * pc + start[1] + 1, (goal[0] + 1) * pc + goal[1] + 1
        if not (np.isfinite(self._flat[s]) and np.isfinite(self._flat[t])):
            return None
        parent, cost = _search(self._flat, rows + 2, pc, s, t, self.diagonal_cost,
                               self.corner_cutting, self._w_min)
        if not np.isfinite(cost):
            return None
        return _trace(parent, s, t, pc), float(cost)


def plan_cells(
    weights: NDArray[np.float32],
    start: tuple[int, int],
    goal: tuple[int, int],
    diagonal_cost: float = SQRT2,
    corner_cutting: bool = False,
) -> tuple[NDArray[np.int64], float] | None:
    """One-off optimal grid path (see :class:`GridPlanner` to plan repeatedly).

    Returns:
        ((N, 2) cells from start to goal, cost), or None when the goal cannot be reached.

    Raises:
        ValueError: On bad weights or cells outside the grid.
    """
    return GridPlanner(weights, diagonal_cost, corner_cutting).plan(start, goal)


def snap_to_traversable(traversable: NDArray[np.bool_], cell: tuple[int, int],
                        radius_cells: float) -> tuple[int, int] | None:
    """The nearest traversable cell within a radius (the cell itself if it is one)."""
    rows, cols = traversable.shape
    r0, c0 = cell
    if 0 <= r0 < rows and 0 <= c0 < cols and traversable[r0, c0]:
        return cell
    k = math.ceil(radius_cells)
    rr, cc = np.mgrid[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1]
    d2 = (rr - r0) ** 2 + (cc - c0) ** 2
    ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols) & (d2 <= radius_cells**2)
    ok[ok] = traversable[rr[ok], cc[ok]]
    if not ok.any():
        return None
    best = np.argmin(np.where(ok, d2, np.iinfo(np.int64).max))
    return int(rr.flat[best]), int(cc.flat[best])


class CostMapPlanner:
    """Plans between map-frame points on one cost map (the planner service).

    A start or goal inside an obstacle (or its inflation) moves to the nearest traversable
    cell within ``snap_radius_m``.

    Args:
        costmap: The inflated cost map.
        cost_weight: How strongly costs push paths from obstacles (0: shortest).
        snap_radius_m: How far a start or goal may move to free space.
        diagonal_cost: Step length of diagonal moves.
    """

    def __init__(self, costmap: CostMap, cost_weight: float = 3.0, snap_radius_m: float = 0.3,
                 diagonal_cost: float = SQRT2) -> None:
        self.costmap = costmap
        self.snap_radius_m = snap_radius_m
        self.grid = GridPlanner(costmap.weights(cost_weight), diagonal_cost)
        self._free = costmap.traversable

    def snap(self, name: str, xy_m: tuple[float, float]) -> tuple[int, int]:
        """The traversable cell for a point, or PlanError with the reason."""
        cell = self.costmap.world_to_cell(*xy_m)
        if not self.costmap.in_bounds(*cell):
            raise PlanError(f"{name} ({xy_m[0]:.2f}, {xy_m[1]:.2f}) m is outside the map")
        snapped = snap_to_traversable(self._free, cell,
                                      self.snap_radius_m / self.costmap.resolution_m)
        if snapped is None:
            raise PlanError(f"{name} ({xy_m[0]:.2f}, {xy_m[1]:.2f}) m is in an obstacle with no "
                            f"free cell within {self.snap_radius_m} m")
        return snapped

    def plan(self, start_xy_m: tuple[float, float], goal_xy_m: tuple[float, float]
             ) -> Path | None:
        """The optimal path, or None if none exists.

        Raises:
            PlanError: If the start or goal is outside the map or cannot be snapped.
        """
        start, goal = self.snap("start", start_xy_m), self.snap("goal", goal_xy_m)
        found = self.grid.plan(start, goal)
        if found is None:
            return None
        cells, cost = found
        return Path(cells=cells, points_xy_m=self.costmap.cells_to_world(cells), cost=cost)


def plan(
    costmap: CostMap,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float],
    cost_weight: float = 3.0,
    snap_radius_m: float = 0.3,
) -> Path | None:
    """Plan once on a cost map (see :class:`CostMapPlanner` to plan repeatedly).

    Returns:
        The path, or None if no path exists.

    Raises:
        PlanError: If the start or goal is outside the map or cannot be snapped.
    """
    return CostMapPlanner(costmap, cost_weight, snap_radius_m).plan(start_xy_m, goal_xy_m)
