"""The approach's and the search's decisions as pure functions, and the motion primitives."""

import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.motion import BackUp, DriveOnHeading, TurnTo
from navigation.detour import DetourConfig, Side, clearer_side, plan_detour
from navigation.search_places import PlaceKind, look_out, near_any, search_places, tour_order
from navigation.stall import StallConfig, StallMonitor
from perception.geometry import BlockedTest, object_beyond_stop
from perception.proposals import Box
from tests.fakes import FakeRobot

ANGLES = np.radians(np.arange(-90, 91, dtype=np.float64))
FX = 160 / math.tan(math.radians(40))


class _Camera:
    fx_px = fy_px = FX
    cx_px = 160.0


class _Scan:
    def __init__(self, ranges):
        self.angles_rad = ANGLES
        self.ranges_m = np.asarray(ranges, np.float32)


def _drive(monitor, start_ahead, end_ahead, ranges_change=0.0, steps=10, length=0.4):
    """Feed ``steps`` updates over ``length`` m of odometry; whether any said stalled."""
    ranges = np.full(181, 3.0, np.float32)
    verdicts = []
    for k in range(steps + 1):
        share = k / steps
        ahead = start_ahead + share * (end_ahead - start_ahead)
        verdicts.append(monitor.update((share * length, 0.0), ahead,
                                       ranges + share * ranges_change))
    return any(verdicts)


def test_a_stall_is_a_stretch_driven_on_the_odometry_that_the_laser_did_not_see():
    assert _drive(StallMonitor(), 0.8, 0.8)  # near: the range ahead stayed
    assert not _drive(StallMonitor(), 0.8, 0.4)  # it came nearer with the stretch
    assert not _drive(StallMonitor(), 0.35, 0.93)  # what was ahead left the beams
    assert _drive(StallMonitor(), 2.5, 2.5)  # far: no beam changed
    assert not _drive(StallMonitor(), 2.5, 2.5, ranges_change=0.3)  # far: the walls moved
    assert not _drive(StallMonitor(StallConfig(stretch_m=1.0)), 0.8, 0.8)  # too short


def test_the_clearer_side_is_the_one_whose_nearest_return_is_further():
    ranges = np.full(181, 4.0, np.float32)
    ranges[ANGLES < -math.radians(30)] = 0.5  # something close on the right
    assert clearer_side(ANGLES, ranges, 30.0) is Side.LEFT
    assert clearer_side(ANGLES, ranges[::-1].copy(), 30.0) is Side.RIGHT
    ranges[:] = 4.0
    ranges[np.abs(ANGLES) < math.radians(10)] = 0.3  # straight ahead does not count
    assert clearer_side(ANGLES, ranges, 30.0) is Side.LEFT


def test_a_detour_goes_out_to_its_side_past_the_obstacle_and_faces_the_old_line():
    config = DetourConfig()
    plan = plan_detour((1.0, 2.0, math.pi / 2), Side.RIGHT, 0.5, 2.0, config, back_m=0.2)
    assert plan.out_heading_rad == pytest.approx(math.pi / 2 - math.radians(config.turn_deg))
    assert plan.heading_rad == pytest.approx(math.pi / 2)
    assert plan.past_m == pytest.approx(0.5 + config.pass_m) and plan.back_m == 0.2
    assert plan.face_xy_m == pytest.approx((1.0, 4.0))
    # The object at least a margin beyond the obstacle, whatever the estimate said.
    near = plan_detour((0.0, 0.0, 0.0), Side.LEFT, 0.5, 0.1, config)
    assert near.face_xy_m == pytest.approx((0.5 + config.margin_m, 0.0))


def test_a_stop_is_at_an_obstacle_when_the_box_is_too_small_or_the_laser_passes_it():
    # A 5-pixel box: even a 6 cm fruit is 1.9 m away, far beyond a stop at 0.2 m.
    small = Box(158, 100, 5, 5)
    blocked = object_beyond_stop(small, small, (320, 240), _Camera(), _Scan(np.full(181, 0.2)),
                                 0.2, BlockedTest())
    assert blocked == pytest.approx(0.06 * FX / 5)
    # A box of an orange's size at 0.2 m, with the laser at 0.2 m through it: the object.
    big = Box(120, 100, 80, 80)
    scan = _Scan(np.full(181, 0.2))
    assert object_beyond_stop(big, big, (320, 240), _Camera(), scan, 0.2, BlockedTest()) is None
    # The beams through the box read 1.4 m while those straight ahead stop at 0.55 m.
    box = Box(140, 100, 40, 40)  # 40 px at 1.4 m: 29 cm, a fruit's size
    ranges = np.full(181, 1.4)
    ranges[np.abs(ANGLES) < math.radians(0.5)] = 0.55  # a post's corner on the line
    beyond = object_beyond_stop(box, None, (320, 240), _Camera(), _Scan(ranges), 0.55,
                                BlockedTest())
    assert beyond is not None and beyond > 1.0
    # A small box cut by the frame's edge is cut, not small.
    edge = Box(0, 100, 5, 5)
    assert object_beyond_stop(edge, edge, (320, 240), _Camera(), _Scan(np.full(181, 0.2)),
                              0.2, BlockedTest()) is None


def test_the_search_places_start_here_and_tour_the_corners_nearest_next():
    corners = [(0.0, 0.0), (4.0, 0.0), (0.0, 3.0), (4.0, 3.0)]
    assert tour_order(corners, (3.5, 0.5)) == [(4.0, 0.0), (4.0, 3.0), (0.0, 3.0), (0.0, 0.0)]
    places = search_places(corners, (3.5, 0.5))
    assert [p.kind for p in places] == [PlaceKind.HERE] + [PlaceKind.CORNER] * 4
    assert places[0].xy_m is None and places[1].xy_m == (4.0, 0.0)
    look = look_out((1.0, -1.0), (4.0, 3.0))
    assert look.kind is PlaceKind.SIGHTING and look.xy_m == pytest.approx((3.4, 2.2))
    assert look_out((0.0, 0.0), (0.5, 0.0)).xy_m == pytest.approx((0.0, 0.0))
    assert near_any((4.0, 3.0), [(4.1, 3.0)]) and not near_any((4.0, 3.0), [(5.0, 3.0)])
    assert not near_any(None, [(0.0, 0.0)])


def _primitive(behaviour, robot, goal, ticks=300):
    bb = py_trees.blackboard.Client(name="test")
    for key in (keys.DETOUR, keys.ODOMETRY, keys.SCAN):
        bb.register_key(key, access=Access.WRITE)
    bb.set(keys.DETOUR, goal)
    behaviour.setup(robot=robot)
    statuses = []
    for _ in range(ticks):
        bb.set(keys.ODOMETRY, robot.odometry())
        bb.set(keys.SCAN, robot.scan())
        behaviour.tick_once()
        statuses.append(behaviour.status)
        robot.step()
        if behaviour.status != Status.RUNNING:
            break
    return statuses


def test_turn_to_faces_a_heading_or_a_point():
    robot = FakeRobot()
    statuses = _primitive(TurnTo("Turn", keys.DETOUR, lambda g: g), robot, 1.0)
    assert statuses[-1] == Status.SUCCESS and robot.yaw == pytest.approx(1.0, abs=0.06)
    statuses = _primitive(TurnTo("Face", keys.DETOUR, lambda g: g), robot, (0.0, -2.0))
    assert statuses[-1] == Status.SUCCESS
    assert robot.yaw == pytest.approx(-math.pi / 2, abs=0.06)
    assert robot.commands[-1] == (0.0, 0.0)


def test_drive_on_heading_stops_after_its_distance_or_short_of_an_obstacle():
    robot = FakeRobot()
    statuses = _primitive(DriveOnHeading("Drive", keys.DETOUR, lambda g: g), robot, 0.5)
    assert statuses[-1] == Status.SUCCESS and robot.x == pytest.approx(0.5, abs=0.03)
    robot = FakeRobot(ahead_m=lambda x: 1.0 - x)
    statuses = _primitive(DriveOnHeading("Drive", keys.DETOUR, lambda g: g, clear_m=0.375),
                          robot, 3.0)
    assert statuses[-1] == Status.SUCCESS and robot.x == pytest.approx(0.625, abs=0.03)
    robot = FakeRobot(ahead_m=lambda x: 0.1)  # it does not look behind
    statuses = _primitive(BackUp("Back", keys.DETOUR, lambda g: g), robot, 0.2)
    assert statuses[-1] == Status.SUCCESS and robot.x == pytest.approx(-0.2, abs=0.03)
    assert robot.commands[-1] == (0.0, 0.0)


def test_a_preempted_drive_is_invalid_and_has_stopped_the_wheels():
    robot = FakeRobot()
    drive = DriveOnHeading("Drive", keys.DETOUR, lambda g: g)
    statuses = _primitive(drive, robot, 5.0, ticks=5)
    assert statuses[-1] == Status.RUNNING and robot.v > 0
    drive.stop(Status.INVALID)
    assert drive.status == Status.INVALID and robot.commands[-1] == (0.0, 0.0)
