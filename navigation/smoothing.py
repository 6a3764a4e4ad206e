"""Any-angle paths: line-of-sight tests, shortcutting a grid path, and the any-angle optimum.

``line_of_sight`` walks every cell a segment between two cell centres touches (Amanatides
and Woo's traversal; where it passes exactly through a cell corner, both side cells must be
free), so a path whose segments pass it never enters a blocked cell.

``shortcut`` turns an A* cell path into an any-angle polyline by keeping, from each kept
point, the farthest later point still in sight (greedy string pulling, from both ends,
keeping the shorter). ``smooth`` then pulls it taut: the shortest path through the
shortcut's vertices and the obstacle corners near the raw path, because a cost-aware A*
path runs down the middle of passages while the shortest path bends at the corners.

``shortest_any_angle`` is the reference: Dijkstra over the visibility graph of the start,
the goal and the free cells at convex obstacle corners (shortest paths among obstacles bend
only at convex corners), so it is the shortest polyline through cell centres in the same
free space. Reference: Lozano-Perez and Wesley (1979); Nash et al., Theta* (2007), for the
any-angle framing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


@njit(cache=True)
def _los(free: NDArray[np.bool_], r0: int, c0: int, r1: int, c1: int) -> bool:
    rows, cols = free.shape
    if not free[r0, c0] or not free[r1, c1]:
        return False
    dr, dc = r1 - r0, c1 - c0
    step_r = 1 if dr > 0 else -1
    step_c = 1 if dc > 0 else -1
    adr, adc = abs(dr), abs(dc)
    r, c = r0, c0
    # Parametric distance to the next row / column boundary, in units of the segment.
    t_r = 0.5 / adr if adr > 0 else np.inf
    t_c = 0.5 / adc if adc > 0 else np.inf
    dt_r = 1.0 / adr if adr > 0 else np.inf
    dt_c = 1.0 / adc if adc > 0 else np.inf
    while r != r1 or c != c1:
        if abs(t_r - t_c) < 1e-12:
            if not free[r + step_r, c] or not free[r, c + step_c]:
                return False
            r += step_r
            c += step_c
            t_r += dt_r
            t_c += dt_c
        elif t_r < t_c:
            r += step_r
            t_r += dt_r
        else:
            c += step_c
            t_c += dt_c
        if r < 0 or r >= rows or c < 0 or c >= cols or not free[r, c]:
            return False
    return True


def line_of_sight(free: NDArray[np.bool_], a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True if the segment between the centres of cells ``a`` and ``b`` stays in free cells."""
    return bool(_los(np.ascontiguousarray(free), int(a[0]), int(a[1]), int(b[0]), int(b[1])))


@njit(cache=True)
def _pull(free: NDArray[np.bool_], cells: NDArray[np.int64]) -> NDArray[np.int64]:
    n = cells.shape[0]
    keep = [0]
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not _los(free, cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1]):
            j -= 1
        keep.append(j)
        i = j
    out = np.empty(len(keep), dtype=np.int64)
    for k in range(len(keep)):
        out[k] = keep[k]
    return out


def _length(cells: NDArray[np.int64]) -> float:
    return float(np.linalg.norm(np.diff(cells.astype(np.float64), axis=0), axis=1).sum())


def shortcut(cells: NDArray[np.int64], free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Greedy line-of-sight shortcutting of a cell path (from both ends, the shorter kept).

    Args:
        cells: (N, 2) (row, col) path, each step to a neighbouring free cell.
        free: Cells the segments may cross.

    Returns:
        (M, 2) subset of the cells, the same first and last, M <= N.
    """
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if len(cells) <= 2:
        return cells.copy()
    mask = np.ascontiguousarray(free)
    forward = cells[_pull(mask, cells)]
    backward = cells[::-1][_pull(mask, np.ascontiguousarray(cells[::-1]))][::-1]
    return forward if _length(forward) <= _length(backward) else np.ascontiguousarray(backward)


def smooth(cells: NDArray[np.int64], free: NDArray[np.bool_],
           corners: NDArray[np.int64] | None = None, corridor_cells: float = 20.0
           ) -> NDArray[np.int64]:
    """Any-angle smoothing of a cell path: shortcutting, then taut through nearby corners.

    The greedy shortcut keeps only points of the raw path, which a cost-aware planner runs
    down the middle of passages; the shortest path bends at obstacle corners instead. So
    the result is the shortest path in the visibility graph of the shortcut's vertices and
    the convex corners within ``corridor_cells`` of the raw path: never longer than the
    shortcut (which is in that graph), and it keeps to the raw path's corridor.

    Args:
        cells: (N, 2) (row, col) path, each step to a neighbouring free cell.
        free: Cells the segments may cross.
        corners: Convex corner cells of ``free`` (computed if None; pass them when
            smoothing many paths on one map).
        corridor_cells: How far from the raw path a corner may be.

    Returns:
        (M, 2) vertices, the same first and last; every segment has line of sight.
    """
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    mask = np.ascontiguousarray(free)
    base = shortcut(cells, mask)
    if len(base) <= 2 or not (mask[tuple(cells[0])] and mask[tuple(cells[-1])]):
        return base
    if corners is None:
        corners = convex_corner_cells(mask)
    cand = corners
    if len(cand):
        lo = cells.min(axis=0) - int(corridor_cells) - 1
        hi = cells.max(axis=0) + int(corridor_cells) + 1
        cand = cand[np.all((cand >= lo) & (cand <= hi), axis=1)]
    if len(cand):
        d2 = ((cand[:, None, :] - cells[None, :, :]) ** 2).sum(-1).min(axis=1)
        cand = cand[d2 <= corridor_cells**2]
    nodes = np.ascontiguousarray(np.vstack([base, cand]).astype(np.int64))
    src, dst, dist = _visibility_edges(mask, nodes)
    graph = csr_matrix((dist, (src, dst)), shape=(len(nodes), len(nodes)))
    goal = len(base) - 1
    d, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(d[goal]):
        return base
    return np.ascontiguousarray(nodes[_chain(pred, goal)])


def convex_corner_cells(free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Free cells diagonal to a blocked cell whose two shared side neighbours are free."""
    f = np.pad(free, 1, constant_values=False)
    core = f[1:-1, 1:-1]
    corner = np.zeros_like(core)
    for dr in (-1, 1):
        for dc in (-1, 1):
            diag = f[1 + dr : f.shape[0] - 1 + dr, 1 + dc : f.shape[1] - 1 + dc]
            side_r = f[1 + dr : f.shape[0] - 1 + dr, 1:-1]
            side_c = f[1:-1, 1 + dc : f.shape[1] - 1 + dc]
            corner |= core & ~diag & side_r & side_c
    return np.argwhere(corner).astype(np.int64)


@njit(cache=True)
def _visibility_edges(free: NDArray[np.bool_], nodes: NDArray[np.int64]
                      ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    n = nodes.shape[0]
    src, dst, dist = [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            if _los(free, nodes[i, 0], nodes[i, 1], nodes[j, 0], nodes[j, 1]):
                d = math.hypot(nodes[i, 0] - nodes[j, 0], nodes[i, 1] - nodes[j, 1])
                src.append(i)
                dst.append(j)
                dist.append(d)
    return np.array(src, dtype=np.int64), np.array(dst, dtype=np.int64), np.array(dist)


def _chain(pred: NDArray[np.int32], goal: int) -> list[int]:
    """Node indexes from node 0 to ``goal`` along Dijkstra's predecessors."""
    chain = [goal]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    return chain[::-1]


def shortest_any_angle(free: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int]
                       ) -> tuple[NDArray[np.int64], float] | None:
    """The shortest polyline through cell centres from start to goal within free cells.

    Args:
        free: Passable cells.
        start: (row, col).
        goal: (row, col).

    Returns:
        ((M, 2) vertices, length in cells), or None if the goal is unreachable.
    """
    mask = np.ascontiguousarray(free)
    nodes = np.vstack([np.array([start, goal], dtype=np.int64), convex_corner_cells(mask)])
    src, dst, dist = _visibility_edges(mask, nodes)
    if len(src) == 0:
        return None
    graph = csr_matrix((dist, (src, dst)), shape=(len(nodes), len(nodes)))
    d, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(d[1]):
        return None
    return nodes[_chain(pred, 1)], float(d[1])
