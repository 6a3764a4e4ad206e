"""The navigation stack in the simulator: mapping, following, localisation (marked sim)."""

import math

import numpy as np
import pytest

from executive.mapping import cached_house_map
from executive.navigate import drive_to, localise_tick
from navigation.pure_pursuit import FollowStatus
from navigation.stack import NavigationStack
from sim_world.scenario import load_scenario
from sim_world.world import World

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def house():
    scenario = load_scenario()
    return scenario, cached_house_map(scenario)


def _error(world, stack):
    tx, ty, tyaw = world.robot_pose()
    e = stack.localiser.pose
    return math.hypot(e[0] - tx, e[1] - ty), abs((e[2] - tyaw + math.pi) % (2 * math.pi) - math.pi)


def test_house_map_has_walls_free_rooms_and_is_cached(house, _asset_cache):
    scenario, grid = house
    for room in scenario.layout.rooms:
        assert grid.free[grid.world_to_cell(*room.goal_xy_m)]
    assert grid.occupied[grid.world_to_cell(5.0, 3.5)]  # the wall between hall and kitchen
    assert grid.free[grid.world_to_cell(5.0, 2.0)]  # its doorway
    assert list((_asset_cache / "maps").glob("*.yaml"))
    again = cached_house_map(scenario)
    np.testing.assert_array_equal(again.data, grid.data)


@pytest.mark.parametrize("room", ["hall", "kitchen", "living room", "bedroom"])
def test_follower_reaches_every_room_goal_from_the_default_start(house, room):
    scenario, grid = house
    goal = scenario.layout.room(room).goal_xy_m
    errors = []
    with World(scenario) as world:
        stack = NavigationStack(grid, np.random.default_rng(0))
        stack.localiser.start_at(*world.robot_pose())
        result = drive_to(world.robot, world.step_seconds, stack, goal, timeout_s=60.0,
                          on_tick=lambda: errors.append(_error(world, stack)))
        x, y, _ = world.robot_pose()
    assert result.status is FollowStatus.ARRIVED, result
    assert math.hypot(x - goal[0], y - goal[1]) < 0.15
    e = np.array(errors)
    assert np.sqrt((e[:, 0] ** 2).mean()) < 0.05
    assert np.degrees(np.sqrt((e[:, 1] ** 2).mean())) < 2.0


def _settle_time(world, stack, limit_s):
    start, since = world.time_s, None
    while world.time_s - start < limit_s:
        world.robot.drive(0.0, 0.6)
        world.step_seconds(0.1)
        localise_tick(world.robot, stack)
        pos, yaw = _error(world, stack)
        if pos < 0.2 and yaw < 0.2:
            since = world.time_s - start if since is None else since
            if world.time_s - start - since >= 1.0:
                return since
        else:
            since = None
    return math.inf


def test_localisation_recovers_from_a_kidnap_and_from_nothing(house):
    scenario, grid = house
    with World(scenario) as world:
        stack = NavigationStack(grid, np.random.default_rng(1))
        world.set_robot_pose(7.0, 2.0, 1.0)
        stack.localiser.start_at(7.0, 2.0, 1.0)
        assert _settle_time(world, stack, 3.0) < 1.0
        world.set_robot_pose(2.5, 5.8, -2.0)  # 6.6 m away, the filter is not told
        assert _error(world, stack)[0] > 3.0
        assert _settle_time(world, stack, 12.0) < 10.0
        fresh = NavigationStack(grid, np.random.default_rng(2))
        fresh.localiser.start_global()
        assert _settle_time(world, fresh, 17.0) < 15.0


@pytest.mark.parametrize("seed", [0, 2])
def test_the_estimate_stays_put_beside_a_table(house, seed):
    # Nose to the bedroom table: beams end on its outline, some a centimetre inside the
    # never-observed cells within; those are hits, or look-alike places win the cloud.
    scenario, grid = house
    pose = (2.082, 7.381, 1.344)
    with World(scenario) as world:
        world.set_robot_pose(*pose)
        stack = NavigationStack(grid, np.random.default_rng(seed))
        stack.localiser.start_at(*pose)
        worst = 0.0
        for _ in range(50):
            world.step_seconds(0.1)
            localise_tick(world.robot, stack)
            worst = max(worst, _error(world, stack)[0])
    assert worst < 0.1
