"""Shortest driveable distances over a grid of free cells (Dijkstra, 16-connected).

Used to score runs (the shortest path of SPL) and to tell whether a goal region can be
reached at all. Pure: no simulator; scipy's sparse-graph Dijkstra does the search.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

MOVES: tuple[tuple[tuple[int, int], tuple[tuple[int, int], ...]], ...] = (
    ((0, 1), ()), ((1, 0), ()),
    ((1, 1), ((0, 1), (1, 0))), ((1, -1), ((0, -1), (1, 0))),
    ((1, 2), ((0, 1), (1, 1))), ((2, 1), ((1, 0), (1, 1))),
    ((1, -2), ((0, -1), (1, -1))), ((2, -1), ((1, 0), (1, -1))),
)
"""Each undirected move once, (row, col) offset and the cells it passes through."""


def distances_m(free: NDArray[np.bool_], resolution_m: float,
                start_cell: tuple[int, int]) -> NDArray[np.float64]:
    """Geodesic distance in metres from one cell to every cell (inf where unreachable).

    16-connected: side, diagonal and knight moves at their Euclidean lengths, each needing
    the cells it passes free, so a straight line costs at most 2.7 % more than it is long
    (the 8-connected octile metric: up to 8.2 %).

    Args:
        free: (rows, cols) cells the robot's centre may occupy.
        resolution_m: Cell size.
        start_cell: (row, col); a start outside the free cells reaches nothing.
    """
    free = np.asarray(free, dtype=bool)
    rows, cols = free.shape
    r0, c0 = start_cell
    if not (0 <= r0 < rows and 0 <= c0 < cols and free[r0, c0]):
        return np.full(free.shape, np.inf)
    padded = np.pad(free, 2)  # a ring of blocked cells: neighbours need no bounds checks
    width = cols + 4
    cells = np.flatnonzero(padded)
    flat = padded.ravel()
    src, dst, cost = [], [], []
    for (dr, dc), passes in MOVES:
        ok = flat[cells + dr * width + dc].copy()
        for pr, pc in passes:
            ok &= flat[cells + pr * width + pc]
        src.append(cells[ok])
        dst.append(cells[ok] + dr * width + dc)
        cost.append(np.full(int(ok.sum()), math.hypot(dr, dc)))
    graph = coo_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))),
                       shape=(flat.size, flat.size)).tocsr()
    reached = dijkstra(graph, directed=False, indices=(r0 + 2) * width + c0 + 2)
    return np.asarray(reached).reshape(padded.shape)[2:-2, 2:-2] * resolution_m


def shortest_to_region_m(free: NDArray[np.bool_], resolution_m: float,
                         start_cell: tuple[int, int], region: NDArray[np.bool_]
                         ) -> float | None:
    """Shortest driveable distance from a cell into a region of cells; None if it cannot."""
    reach = distances_m(free, resolution_m, start_cell)[np.asarray(region, dtype=bool) & free]
    best = float(reach.min()) if reach.size else math.inf
    return best if math.isfinite(best) else None
