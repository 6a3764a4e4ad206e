import math

import numpy as np
import pytest

from navigation.costmap import inflate
from navigation.goal_sampling import GoalSamplingError, sample_goal
from navigation.occupancy_grid import FREE, OCCUPIED, OccupancyGrid
from tests.synthetic import box_room


def test_goals_are_near_free_and_repeatable():
    cm = inflate(box_room(), robot_radius_m=0.2, inflation_radius_m=0.4)
    goals = [sample_goal((3.0, 1.5), cm, np.random.default_rng(s), radius_m=0.5,
                         reachable_from_xy_m=(0.5, 0.5)) for s in range(50)]
    for x, y in goals:
        assert math.hypot(x - 3.0, y - 1.5) <= 0.5
        assert cm.traversable[cm.world_to_cell(x, y)]
    assert len(set(goals)) > 40  # really random
    assert sample_goal((3.0, 1.5), cm, np.random.default_rng(1)) == sample_goal(
        (3.0, 1.5), cm, np.random.default_rng(1))


def test_goal_in_a_closed_off_pocket_is_not_reachable():
    data = np.full((60, 60), FREE, dtype=np.int8)
    data[:, 30] = OCCUPIED  # a wall splits the map in two
    cm = inflate(OccupancyGrid(data, 0.05, (0.0, 0.0)), robot_radius_m=0.1,
                 inflation_radius_m=0.2)
    with pytest.raises(GoalSamplingError, match=r"no route to a free goal within 0\.3 m"):
        sample_goal((2.2, 1.5), cm, np.random.default_rng(0), radius_m=0.3,
                    reachable_from_xy_m=(0.5, 0.5))
    x, _ = sample_goal((2.2, 1.5), cm, np.random.default_rng(0), radius_m=0.3)
    assert x > 1.5  # without the reachability constraint it lands on the far side
