import numpy as np
import pytest

from navigation.costmap import INSCRIBED, LETHAL, inflate
from navigation.occupancy_grid import FREE, OCCUPIED, OccupancyGrid


def _single_obstacle():
    data = np.full((61, 61), FREE, dtype=np.int8)
    data[30, 30] = OCCUPIED
    return OccupancyGrid(data, 0.05, (0.0, 0.0))


def test_inflation_costs_fall_with_distance_like_nav2():
    cm = inflate(_single_obstacle(), robot_radius_m=0.2, inflation_radius_m=0.6, cost_scaling=6)
    row = cm.costs[30, 30:]
    assert row[0] == LETHAL
    d = cm.distance_m[30, 30:]
    assert np.all(row[(d > 0) & (d <= 0.2)] == INSCRIBED)
    outer = (d > 0.2) & (d <= 0.6)
    assert np.all(np.diff(row[outer].astype(int)) <= 0) and row[outer].max() <= 252
    assert np.all(row[d > 0.6] == 0)
    k = int(np.argmax(outer))
    assert row[k] == pytest.approx(252 * np.exp(-6 * (d[k] - 0.2)), abs=1)


def test_unknown_space_is_an_obstacle_and_weights_block_it():
    data = np.full((20, 20), -1, dtype=np.int8)
    data[5:15, 5:15] = FREE
    cm = inflate(OccupancyGrid(data, 0.05, (0.0, 0.0)), robot_radius_m=0.1,
                 inflation_radius_m=0.2)
    assert not cm.traversable[0, 0] and cm.traversable[10, 10]
    w = cm.weights(3.0)
    assert np.isinf(w[0, 0]) and 1.0 <= w[10, 10] < np.inf


def test_bad_radii_are_refused():
    with pytest.raises(ValueError, match="robot_radius_m <= inflation_radius_m"):
        inflate(_single_obstacle(), robot_radius_m=0.5, inflation_radius_m=0.2)
