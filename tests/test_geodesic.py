import math

import numpy as np

from navigation.geodesic import distances_m, shortest_to_region_m


def test_straight_and_slanted_lines_cost_about_their_length():
    free = np.ones((120, 120), dtype=bool)
    d = distances_m(free, 0.05, (0, 0))
    for r, c in ((0, 119), (119, 119), (40, 119), (119, 17)):
        assert math.hypot(r, c) * 0.05 <= d[r, c] <= 1.03 * math.hypot(r, c) * 0.05


def test_a_wall_forces_the_way_round_and_a_closed_room_is_unreachable():
    free = np.ones((40, 40), dtype=bool)
    free[:35, 20] = False  # a wall with a gap at its far end
    around = distances_m(free, 0.1, (0, 10))[0, 30]
    assert around > 2 * 3.5
    region = np.zeros_like(free)
    region[0, 30] = True
    assert shortest_to_region_m(free, 0.1, (0, 10), region) == around
    free[35:, 20] = False  # the gap closed
    assert shortest_to_region_m(free, 0.1, (0, 10), region) is None
    assert np.isinf(distances_m(free, 0.1, (0, 30))[0, 10])


def test_a_start_outside_the_free_cells_reaches_nothing():
    free = np.ones((5, 5), dtype=bool)
    free[2, 2] = False
    assert np.isinf(distances_m(free, 1.0, (2, 2))).all()
    assert np.isinf(distances_m(free, 1.0, (9, 0))).all()
    assert shortest_to_region_m(free, 1.0, (0, 0), np.zeros((5, 5), dtype=bool)) is None
