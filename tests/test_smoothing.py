from itertools import pairwise

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from navigation.astar import plan_cells
from navigation.smoothing import (
    convex_corner_cells,
    line_of_sight,
    shortcut,
    shortest_any_angle,
    smooth,
)


def _length(cells):
    return float(np.linalg.norm(np.diff(np.asarray(cells, float), axis=0), axis=1).sum())


def test_line_of_sight_basics():
    free = np.ones((10, 10), dtype=bool)
    assert line_of_sight(free, (0, 0), (9, 9)) and line_of_sight(free, (9, 0), (0, 7))
    free[5, :8] = False
    assert not line_of_sight(free, (0, 0), (9, 0))
    assert line_of_sight(free, (0, 9), (9, 9))
    # A diagonal passing exactly through a corner between two blocked cells is refused.
    diag = np.ones((3, 3), dtype=bool)
    diag[0, 1] = diag[1, 0] = False
    assert not line_of_sight(diag, (0, 0), (1, 1))
    assert line_of_sight(free, (2, 2), (2, 2))


def test_line_of_sight_never_misses_a_blocked_cell_it_crosses():
    rng = np.random.default_rng(3)
    for _ in range(300):
        free = rng.random((15, 15)) > 0.15
        a, b = (tuple(int(v) for v in rng.integers(0, 15, 2)) for _ in range(2))
        if not line_of_sight(free, a, b):
            continue
        t = np.linspace(0, 1, 2000)
        pts = np.outer(1 - t, a) + np.outer(t, b)
        cells = np.floor(pts + 0.5).astype(int)  # cell centres are integers
        assert free[cells[:, 0], cells[:, 1]].all()


@st.composite
def rooms(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    free = np.ones((30, 30), dtype=bool)
    for _ in range(draw(st.integers(0, 6))):
        r, c = rng.integers(0, 26, 2)
        h, w = rng.integers(2, 8, 2)
        free[r : r + h, c : c + w] = False
    cells = np.argwhere(free)
    a, b = cells[rng.integers(len(cells), size=2)]
    return free, tuple(a), tuple(b)


@settings(max_examples=80, deadline=None)
@given(rooms())
def test_smoothed_paths_see_along_every_segment_and_approach_the_any_angle_optimum(room):
    free, a, b = room
    weights = np.where(free, 1.0, np.inf).astype(np.float32)
    found = plan_cells(weights, a, b)
    if found is None:
        assert shortest_any_angle(free, a, b) is None or a == b
        return
    raw = found[0]
    short = shortcut(raw, free)
    taut = smooth(raw, free, corridor_cells=40)
    for path in (short, taut):
        assert tuple(path[0]) == a and tuple(path[-1]) == b
        assert all(line_of_sight(free, tuple(p), tuple(q)) for p, q in pairwise(path))
    assert _length(taut) <= _length(short) + 1e-9 <= _length(raw) + 1e-9
    if a != b:
        best = shortest_any_angle(free, a, b)
        assert best is not None
        # The reference bends only at convex corners; on a grid, a path through other cell
        # centres can be a little shorter still, never much.
        assert 0.95 * best[1] <= _length(taut) <= 1.02 * best[1]


def test_convex_corners_are_found():
    free = np.ones((8, 8), dtype=bool)
    free[3:5, 3:5] = False
    corners = {tuple(c) for c in convex_corner_cells(free)}
    assert corners == {(2, 2), (2, 5), (5, 2), (5, 5)}
