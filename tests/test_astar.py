import heapq
import math

import numpy as np
import pyastar2d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navigation.astar import SQRT2, GridPlanner, PlanError, plan, plan_cells, snap_to_traversable
from navigation.costmap import inflate
from tests.synthetic import box_room

MOVES = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def brute_force_cost(w, start, goal, diagonal_cost, corner_cutting):
    """Plain Dijkstra over the same move model: the reference optimum."""
    rows, cols = w.shape
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) == goal:
            return d
        if d > dist[(r, c)]:
            continue
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < rows and 0 <= nc < cols) or not np.isfinite(w[nr, nc]):
                continue
            diagonal = dr and dc
            if diagonal and not corner_cutting and not (
                    np.isfinite(w[r, nc]) and np.isfinite(w[nr, c])):
                continue
            nd = d + (diagonal_cost if diagonal else 1.0) * float(w[nr, nc])
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                heapq.heappush(heap, (nd, (nr, nc)))
    return None


@st.composite
def grids(draw):
    rows, cols = draw(st.integers(3, 12)), draw(st.integers(3, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    w = rng.uniform(1.0, 4.0, size=(rows, cols)).astype(np.float32)
    w[rng.random((rows, cols)) < draw(st.floats(0.0, 0.45))] = np.inf
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    start = cells[draw(st.integers(0, len(cells) - 1))]
    goal = cells[draw(st.integers(0, len(cells) - 1))]
    w[start] = w[goal] = np.float32(rng.uniform(1.0, 4.0))
    return w, start, goal


def _check_path(w, cells, cost, diagonal_cost, corner_cutting):
    steps = np.diff(cells, axis=0)
    assert np.all(np.abs(steps).max(axis=1) == 1)  # neighbouring cells only
    assert np.all(np.isfinite(w[cells[:, 0], cells[:, 1]]))  # never in an obstacle
    total = 0.0
    for (r, c), (dr, dc) in zip(cells[:-1], steps, strict=True):
        diagonal = dr and dc
        if diagonal and not corner_cutting:
            assert np.isfinite(w[r, c + dc]) and np.isfinite(w[r + dr, c])  # no squeezing
        total += (diagonal_cost if diagonal else 1.0) * float(w[r + dr, c + dc])
    assert total == pytest.approx(cost, rel=1e-5)


@settings(max_examples=150, deadline=None)
@given(grids(), st.sampled_from([(SQRT2, False), (1.0, True), (1.5, False)]))
def test_astar_cost_equals_brute_force_and_path_is_legal(case, mode):
    w, start, goal = case
    diagonal_cost, corner_cutting = mode
    expected = brute_force_cost(w, start, goal, diagonal_cost, corner_cutting)
    found = plan_cells(w, start, goal, diagonal_cost, corner_cutting)
    if expected is None:
        assert found is None
        return
    assert found is not None
    cells, cost = found
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    assert cost == pytest.approx(expected, rel=1e-5)
    _check_path(w, cells, cost, diagonal_cost, corner_cutting)


@settings(max_examples=60, deadline=None)
@given(grids())
def test_same_optimal_cost_as_pyastar2d_on_its_cost_model(case):
    w, start, goal = case
    theirs = pyastar2d.astar_path(w, start, goal, allow_diagonal=True)
    ours = GridPlanner(w, diagonal_cost=1.0, corner_cutting=True).plan(start, goal)
    assert (theirs is None) == (ours is None)
    if ours is not None:
        their_cost = float(w[theirs[1:, 0], theirs[1:, 1]].astype(np.float64).sum())
        assert ours[1] == pytest.approx(their_cost, rel=1e-5)


def test_unreachable_goal_returns_none_not_a_fake_path():
    w = np.ones((9, 9), dtype=np.float32)
    w[3, 2:7] = w[5, 2:7] = w[3:6, 2] = w[3:6, 6] = np.inf  # a closed box around (4, 4)
    assert plan_cells(w, (0, 0), (4, 4)) is None
    assert plan_cells(w, (0, 0), (3, 3)) is None  # goal inside an obstacle
    assert plan_cells(w, (0, 0), (0, 0))[0].tolist() == [[0, 0]]


def test_bad_inputs_are_refused():
    w = np.ones((4, 4), dtype=np.float32)
    with pytest.raises(ValueError, match="outside the 4x4 grid"):
        plan_cells(w, (0, 0), (4, 0))
    with pytest.raises(ValueError, match="weights must be >= 1"):
        plan_cells(w * 0.5, (0, 0), (1, 1))
    with pytest.raises(ValueError, match="diagonal_cost"):
        GridPlanner(w, diagonal_cost=3.0)


def test_plan_on_a_costmap_snaps_ends_and_reports_bad_ones():
    cm = inflate(box_room(), robot_radius_m=0.2, inflation_radius_m=0.5)
    path = plan(cm, (0.5, 0.5), (5.5, 3.5))
    assert path is not None and path.length_m > 5.0
    assert np.all(cm.traversable[path.cells[:, 0], path.cells[:, 1]])
    # A goal 0.1 m inside the inflation next to a box snaps to free space.
    near = plan(cm, (0.5, 0.5), (1.0 - 0.1, 1.25))
    assert near is not None
    end = near.points_xy_m[-1]
    assert math.hypot(end[0] - 0.9, end[1] - 1.25) <= 0.3
    with pytest.raises(PlanError, match=r"goal .* is in an obstacle with no free cell within 0\.3"):
        plan(cm, (0.5, 0.5), (1.3, 1.25))  # the middle of a box
    with pytest.raises(PlanError, match=r"start .* is outside the map"):
        plan(cm, (-5.0, 0.5), (1.0, 1.0))


def test_snap_picks_the_nearest_free_cell():
    free = np.zeros((7, 7), dtype=bool)
    free[0, 0] = free[3, 6] = True
    assert snap_to_traversable(free, (3, 3), 3.0) == (3, 6)
    assert snap_to_traversable(free, (3, 3), 2.0) is None
