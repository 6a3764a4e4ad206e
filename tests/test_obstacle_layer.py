"""The obstacle layer (marking and clearing from the laser) and replanning round what it marks."""

import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.navigate import FollowPath, MarkObstacles
from navigation.obstacle_layer import ObstacleLayer, ObstacleLayerConfig
from navigation.occupancy_grid import OccupancyGrid
from navigation.stack import NavigationStack
from tests.fakes import FakeRobot

ROOM = (0.025, 0.025, 3.975, 1.975)  # the fake laser's walls, on the map's border cells


def _room_map() -> OccupancyGrid:
    data = np.zeros((40, 80), np.int8)  # 4 m x 2 m at 5 cm
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return OccupancyGrid(data, 0.05, (0.0, 0.0))


def _scan(robot):
    scan = robot.scan()
    return (robot.x, robot.y, robot.yaw), scan.ranges_m, scan.angles_rad


def test_a_thing_the_map_lacks_is_marked_after_two_scans_and_the_walls_never_are():
    layer = ObstacleLayer(_room_map())
    robot = FakeRobot(room=ROOM, objects=((2.0, 1.0, 0.15),))
    robot.x, robot.y = 0.5, 1.0
    assert not layer.update(*_scan(robot))  # one hit: range noise, perhaps
    assert layer.update(*_scan(robot))
    rows, cols = np.nonzero(layer.marked)
    xs, ys = cols * 0.05 + 0.025, rows * 0.05 + 0.025
    assert len(xs) >= 3 and np.hypot(xs - 2.0, ys - 1.0).max() < 0.25
    assert layer.last_fit is not None and layer.last_fit > 0.8


def test_cells_are_cleared_when_the_laser_sees_through_them_again():
    layer = ObstacleLayer(_room_map())
    robot = FakeRobot(room=ROOM, objects=((2.0, 1.0, 0.15),))
    robot.x, robot.y = 0.5, 1.0
    for _ in range(2):
        layer.update(*_scan(robot))
    assert layer.marked.any()
    robot.objects = ()  # taken away
    assert layer.update(*_scan(robot)) and not layer.marked.any()


def test_a_scan_that_does_not_fit_the_map_marks_nothing():
    # The pose estimate is 0.6 m off (a kidnap): every wall return would be a new obstacle.
    layer = ObstacleLayer(_room_map())
    robot = FakeRobot(room=ROOM)
    robot.x, robot.y = 1.5, 1.0
    pose, ranges, angles = _scan(robot)
    wrong = (pose[0] - 0.6, pose[1] + 0.3, pose[2])
    for _ in range(3):
        assert not layer.update(wrong, ranges, angles)
    assert not layer.marked.any() and layer.last_fit < 0.5
    nans = np.full_like(ranges, np.nan)
    assert not layer.update(pose, nans, angles)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="mark_range_m"):
        ObstacleLayerConfig(mark_range_m=4.0, clear_range_m=3.0)
    with pytest.raises(ValueError, match="hits_to_mark"):
        ObstacleLayerConfig(hits_to_mark=0)


def test_the_stack_rebuilds_its_cost_map_from_what_is_marked():
    stack = NavigationStack(_room_map(), np.random.default_rng(0))
    straight = stack.smoothed_path((0.5, 1.0), (3.5, 1.0))
    assert straight is not None and not stack.blocked_ahead(straight, (0.5, 1.0))
    robot = FakeRobot(room=ROOM, objects=((2.0, 1.0, 0.15),))
    robot.x, robot.y = 0.5, 1.0
    changes = [stack.observe(*_scan(robot)) for _ in range(2)]
    assert changes == [False, True] and stack.revision == 1 and stack.marked >= 3
    assert stack.blocked_ahead(straight, (0.5, 1.0))
    assert not stack.blocked_ahead(straight, (2.6, 1.0))  # what is left is past it
    around = stack.smoothed_path((0.5, 1.0), (3.5, 1.0))
    assert around is not None and np.abs(around[:, 1] - 1.0).max() > 0.25


def test_the_path_check_agrees_cell_for_cell_with_the_rebuilt_cost_map():
    data = np.zeros((40, 80), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[10:14, 30:33] = 100
    data[25:28, 5:9] = -1  # never observed: blocked as a wall is
    stack = NavigationStack(OccupancyGrid(data, 0.05, (0.0, 0.0)), np.random.default_rng(0))
    rng = np.random.default_rng(3)
    rows, cols = np.mgrid[0:40, 0:80]
    centres = np.column_stack([cols.ravel() * 0.05 + 0.025, rows.ravel() * 0.05 + 0.025])
    for count in (0, 1, 7, 60):
        stack.layer.marked[:] = False
        stack.layer.marked.ravel()[rng.choice(data.size, count, replace=False)] = True
        stack._layer_changed()
        expected = ~stack.costmap.traversable.ravel()
        assert np.array_equal(stack.untraversable(centres), expected)
    assert stack.untraversable(np.array([[-1.0, 0.5], [9.0, 0.5]])).size == 0  # off the map


def _drive(robot, stack, ticks=300):
    """MarkObstacles then FollowPath each tick, as the tree runs them; the follower returned."""
    bb = py_trees.blackboard.Client(name="test")
    for key in (keys.POSE, keys.SCAN, keys.PLANNER, keys.PATH):
        bb.register_key(key, access=Access.WRITE)
    bb.set(keys.PLANNER, stack)
    bb.set(keys.PATH, stack.smoothed_path((robot.x, robot.y), (3.5, 1.0)))
    mark = MarkObstacles(lidar_forward_m=0.0)
    follow = FollowPath(lidar_forward_m=0.0)
    follow.setup(robot=robot)
    closest = math.inf
    for _ in range(ticks):
        bb.set(keys.POSE, np.array([robot.x, robot.y, robot.yaw]))
        bb.set(keys.SCAN, robot.scan())
        mark.tick_once()
        follow.tick_once()
        robot.step()
        for ox, oy, r in robot.objects:
            closest = min(closest, math.dist((robot.x, robot.y), (ox, oy)) - r)
        if follow.status != Status.RUNNING:
            break
    return follow, closest


def test_follow_path_plans_round_what_the_laser_marks_on_its_way():
    stack = NavigationStack(_room_map(), np.random.default_rng(0))
    robot = FakeRobot(room=ROOM, objects=((2.0, 1.0, 0.15),))
    robot.x, robot.y = 0.5, 1.0
    follow, closest = _drive(robot, stack)
    assert follow.status == Status.SUCCESS and follow.replans >= 1
    assert closest > 0.2  # never nearer the box than the robot's radius


def test_follow_path_fails_cleanly_when_no_route_is_left():
    stack = NavigationStack(_room_map(), np.random.default_rng(0))
    wall = tuple((2.0, y, 0.12) for y in np.arange(0.15, 1.9, 0.2))  # across the room
    robot = FakeRobot(room=ROOM, objects=wall)
    robot.x, robot.y = 0.5, 1.0
    follow, closest = _drive(robot, stack)
    assert follow.status == Status.FAILURE and "no route" in follow.feedback_message
    assert closest > 0.2
