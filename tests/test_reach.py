"""Fruit on tables: where the camera puts them, from which side they are in reach, and the
behaviours that decide on it, with a fake track and no simulator."""

import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.motion import map_to_odometry
from behaviours.reach import CheckReach, PlanReach
from navigation.costmap import inflate
from navigation.occupancy_grid import OccupancyGrid
from navigation.reach import ReachConfig, in_reach, nearest_side_m, reach_poses
from perception.proposals import Box
from perception.support import CameraMount, Intrinsics, Place, Support, pixel_ray, place_object
from sim_world.interface import CameraIntrinsics, Frame, LaserScan, Odometry
from tests.fakes import FakeRobot

K = Intrinsics(190.7, 190.7, 160.0, 120.0)
MOUNT = CameraMount()
TABLE = Support("kitchen table", (2.0, -0.6, 2.8, 0.6), 0.75)
LOW = Support("coffee table", (1.0, 1.5, 2.0, 2.0), 0.45)


def project(point, pose, k=K, mount=MOUNT):
    """The pixel (u, v) of a map-frame point (x, y, z): the camera model the ray inverts."""
    x, y, yaw = pose
    c, s, p = math.cos(yaw), math.sin(yaw), mount.pitch_rad
    rel = np.array(point) - np.array([x + mount.forward_m * c, y + mount.forward_m * s,
                                      mount.height_m])
    forward = np.array([math.cos(p) * c, math.cos(p) * s, -math.sin(p)])
    right = np.array([s, -c, 0.0])
    down = np.array([-math.sin(p) * c, -math.sin(p) * s, -math.cos(p)])
    depth = rel @ forward
    return k.cx_px + k.fx_px * (rel @ right) / depth, k.cy_px + k.fy_px * (rel @ down) / depth


def fruit_box(centre, pose, radius=0.04):
    """The box a round fruit of ``radius`` centred at ``centre`` (x, y, z) fills."""
    u, v = project(centre, pose)
    top = project((centre[0], centre[1], centre[2] + radius), pose)[1]
    bottom = project((centre[0], centre[1], centre[2] - radius), pose)[1]
    depth = math.dist(centre[:2], pose[:2])
    half_w = max(2, round(K.fx_px * radius / depth))
    half_h = max(2, round((bottom - top) / 2))
    return Box(round(u - half_w), round(v - half_h), 2 * half_w, 2 * half_h)


def laser_range_to(x, pose, mount=MOUNT):
    """The lidar's range straight ahead (the robot looks along +x) to something at ``x``."""
    return x - pose[0] - mount.lidar_forward_m


def test_a_pixels_ray_passes_through_the_point_it_was_projected_from():
    pose = (0.3, -0.2, 0.4)
    point = (2.1, 0.7, 0.5)
    origin, direction = pixel_ray(*project(point, pose), K, MOUNT, pose)
    t = (point[0] - origin[0]) / direction[0]
    assert origin + t * direction == pytest.approx(point, abs=1e-6)


def _place(box, pose, laser_m, supports=(LOW, TABLE)):
    return place_object(box, K, MOUNT, pose, laser_m, supports, 240)


def test_a_fruit_on_a_table_is_placed_on_its_top_within_a_few_centimetres():
    pose = (0.0, 0.0, 0.0)
    fruit = (2.2, 0.3, TABLE.height_m + 0.04)
    # The laser, under the top, stops at the table's pedestal.
    seen = _place(fruit_box(fruit, pose), pose, laser_range_to(2.03, pose))
    assert seen.place is Place.SUPPORT and seen.on.support is TABLE
    assert seen.on.xy == pytest.approx(fruit[:2], abs=0.06)


def test_a_fruit_on_the_floor_where_the_laser_stopped_is_on_the_floor():
    for x in (0.9, 1.6, 2.5):
        pose = (0.0, 0.0, 0.0)
        box = fruit_box((x, 0.0, 0.04), pose)
        assert _place(box, pose, laser_range_to(x - 0.04, pose)).place is Place.FLOOR
    # Close up its lowest rows are below the frame: the laser's stop decides.
    cut = Box(150, 200, 30, 40)
    assert _place(cut, (0.0, 0.0, 0.0), 0.2).place is Place.FLOOR


def test_a_fruit_behind_what_the_laser_stopped_at_is_beyond_it():
    # On the floor 1.3 m behind the low table, seen over it from 0.5 m before its near edge;
    # the laser stops at the pedestal. Its lowest row meets the top's plane beyond the table.
    near = (1.5, 1.0, math.pi / 2)
    behind = fruit_box((1.5, 3.3, 0.04), near)
    assert _place(behind, near, 1.53 - 1.0 - MOUNT.lidar_forward_m).place is Place.BEYOND
    on_top = fruit_box((1.5, 1.9, LOW.height_m + 0.04), near)
    assert _place(on_top, near, 1.53 - 1.0 - MOUNT.lidar_forward_m).place is Place.SUPPORT
    pose = (0.0, 0.0, 0.0)
    # Above the floor line with something else a metre short of the table stopping the laser.
    box = fruit_box((2.2, 0.3, TABLE.height_m + 0.04), pose)
    assert _place(box, pose, laser_range_to(1.0, pose)).place is Place.BEYOND
    # No table where the ray meets table height: on no known support.
    assert _place(box, pose, laser_range_to(2.03, pose), [LOW]).place is Place.BEYOND


def _free(xs, _ys):
    return np.zeros(len(xs), bool)


def test_the_nearest_free_side_is_chosen_and_a_side_against_a_wall_is_not():
    obj = (2.7, 0.4)  # 0.1 m in from the east edge, 0.2 m from the north
    poses = reach_poses(obj, TABLE.bounds, _free)
    assert [p.side for p in poses][:2] == ["east", "north"]
    assert poses[0].distance_m == pytest.approx(0.1 + ReachConfig().standoff_m)
    assert abs(math.remainder(poses[0].heading_rad - math.pi, math.tau)) < 1e-9  # facing west

    def wall_east(xs, _ys):
        return xs >= 3.0

    assert [p.side for p in reach_poses(obj, TABLE.bounds, wall_east)] == ["north"]


def test_a_stop_slides_along_its_side_away_from_a_wall_beside_the_table():
    obj = (2.7, 0.5)  # by the north-east corner; a wall runs 0.05 m north of the table

    def wall_north(_xs, ys):
        return ys >= 0.65

    east = next(p for p in reach_poses(obj, TABLE.bounds, wall_north) if p.side == "east")
    assert east.stop_xy[1] < obj[1] - 0.05  # slid south, clear of the wall
    assert east.distance_m <= ReachConfig().reach_m


def test_the_middle_of_a_large_table_is_out_of_reach_from_every_side():
    obj = TABLE.bounds[0] + 0.4, 0.0
    assert reach_poses(obj, TABLE.bounds, _free) == []
    assert nearest_side_m(obj, TABLE.bounds) == pytest.approx(0.4 + ReachConfig().standoff_m)


def test_in_reach_needs_the_object_near_and_ahead():
    config = ReachConfig()
    assert in_reach((0.0, 0.0, 0.0), (0.4, 0.0), config)
    assert not in_reach((0.0, 0.0, 0.0), (0.5, 0.0), config)
    assert not in_reach((0.0, 0.0, math.pi / 2), (0.4, 0.0), config)


def test_a_side_is_driven_in_from_where_the_robot_stands_on_its_line():
    side = reach_poses((2.5, 0.5), TABLE.bounds, _free)[0]
    assert side.side == "north"
    here = side.from_here((side.stop_xy[0] + 0.05, side.stop_xy[1] + 0.2))
    assert here.approach_xy == pytest.approx((side.stop_xy[0], side.stop_xy[1] + 0.2))
    assert side.from_here((0.0, 3.0)) is side


def test_a_map_frame_goal_is_carried_into_the_odometry_frame():
    pose, odometry = (1.0, 2.0, math.pi / 2), (0.0, 0.0, 0.0)
    assert map_to_odometry(math.pi, pose, odometry) == pytest.approx(math.pi / 2)
    assert map_to_odometry((1.0, 3.0), pose, odometry) == pytest.approx((1.0, 0.0))
    # Odometry drifted 0.5 m and a quarter turn from the map: a point 1 m ahead stays ahead.
    drifted = (4.0, -1.0, -math.pi / 2)
    assert map_to_odometry((1.0, 3.0), pose, drifted) == pytest.approx((4.0, -2.0))
    assert map_to_odometry(pose[2], pose, drifted) == pytest.approx(drifted[2])


def test_a_drive_longer_than_its_limit_fails_without_moving():
    from behaviours.motion import DriveOnHeading

    bb = py_trees.blackboard.Client(name="test-limit")
    for key in (keys.REACH, keys.ODOMETRY, keys.SCAN, keys.POSE, keys.FAULT):
        bb.register_key(key, access=Access.WRITE)
    bb.set(keys.REACH, (5.0, 0.0))  # 5 m ahead in the map: a pose estimate gone wrong
    bb.set(keys.ODOMETRY, Odometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    bb.set(keys.POSE, np.zeros(3))
    bb.set(keys.FAULT, None)
    bb.set(keys.SCAN, LaserScan(np.full(181, 5.0, np.float32), -math.pi / 2, math.pi / 2,
                                math.radians(1), 0.02, 30, 0.0))
    robot = FakeRobot()
    drive = DriveOnHeading("DriveIn", keys.REACH, lambda xy: xy, in_map=True, limit_m=0.8)
    drive.setup(robot=robot)
    drive.tick_once()
    assert drive.status is Status.FAILURE and robot.v == 0.0


class _Track:
    """A track that sees a scripted box (None: lost)."""

    def __init__(self, box, sighting=None):
        self.box = box
        self.sighting = sighting

    def follow(self, _frame, _scan):
        return self.box

    def refind(self, _frame, _scan):
        return self.box


def _blackboard(pose, box, support=None):
    py_trees.blackboard.Blackboard.enable_activity_stream(100)
    bb = py_trees.blackboard.Client(name="test")
    for key in (keys.TRACK, keys.MATCH, keys.CAMERA, keys.SCAN, keys.ODOMETRY, keys.POSE,
                keys.REFERENCE, keys.SUPPORT, keys.OUTCOME, keys.PLANNER, keys.FAULT, keys.STOP):
        bb.register_key(key, access=Access.WRITE)
    ranges = np.full(181, 5.0, np.float32)
    ranges[80:101] = laser_range_to(2.03, pose)
    bb.set(keys.SCAN, LaserScan(ranges, -math.pi / 2, math.pi / 2, math.radians(1), 0.02, 30,
                                0.0))
    bb.set(keys.CAMERA, Frame(np.zeros((240, 320, 3), np.uint8),
                              CameraIntrinsics(320, 240, 80.0), 1.0))
    bb.set(keys.ODOMETRY, Odometry(*pose, 0.0, 0.0, 1.0))
    bb.set(keys.POSE, np.array(pose))
    bb.set(keys.TRACK, _Track(box))
    bb.set(keys.SUPPORT, support)
    bb.set(keys.OUTCOME, None)
    bb.set(keys.FAULT, None)
    bb.set(keys.STOP, None)
    return bb


@pytest.fixture(autouse=True)
def _clear_blackboard():
    yield
    py_trees.blackboard.Blackboard.clear()


def _tick(behaviour):
    behaviour.setup(robot=FakeRobot())
    behaviour.tick_once()
    return behaviour.status


def test_check_reach_takes_a_fruit_on_the_floor_at_the_laser_stop():
    pose = (0.0, 0.0, 0.0)
    bb = _blackboard(pose, fruit_box((0.45, 0.0, 0.04), pose))
    bb.set(keys.SCAN, LaserScan(np.full(181, 0.22, np.float32), -math.pi / 2, math.pi / 2,
                                math.radians(1), 0.02, 30, 0.0))
    assert _tick(CheckReach([TABLE])) is Status.SUCCESS
    assert bb.get(keys.SUPPORT) is None


def test_check_reach_fails_for_a_fruit_on_the_floor_beyond_what_stopped_the_laser_ahead():
    # The laser stopped at something straight ahead; the tracked fruit, on the floor, lies
    # 0.75 m away and 20 degrees to the left.
    pose = (0.0, 0.0, 0.0)
    fruit = (0.75 * math.cos(math.radians(20)), 0.75 * math.sin(math.radians(20)))
    bb = _blackboard(pose, fruit_box((*fruit, 0.04), pose))
    ranges = np.full(181, 5.0, np.float32)
    ranges[87:94] = 0.22
    ranges[105:116] = math.dist(fruit, (MOUNT.lidar_forward_m, 0.0)) - 0.04
    bb.set(keys.SCAN, LaserScan(ranges, -math.pi / 2, math.pi / 2, math.radians(1), 0.02, 30,
                                0.0))
    assert _tick(CheckReach([TABLE])) is Status.FAILURE
    assert bb.get(keys.SUPPORT) is None


def test_check_reach_judges_a_fruit_lost_close_up_where_it_was_last_followed():
    from behaviours.track import Sighting

    # Followed last 0.75 m away and 20 degrees to the left; now out of view, the laser
    # stopped at something else straight ahead: not a fetch.
    pose = (0.0, 0.0, 0.0)
    fruit = (0.75 * math.cos(math.radians(20)), 0.75 * math.sin(math.radians(20)))
    last = Sighting(fruit_box((*fruit, 0.04), pose), CameraIntrinsics(320, 240, 80.0), pose,
                    math.dist(fruit, (MOUNT.lidar_forward_m, 0.0)) - 0.04)
    bb = _blackboard(pose, None)
    bb.set(keys.TRACK, _Track(None, last))
    bb.set(keys.SCAN, LaserScan(np.full(181, 0.22, np.float32), -math.pi / 2, math.pi / 2,
                                math.radians(1), 0.02, 30, 0.0))
    assert _tick(CheckReach([TABLE])) is Status.FAILURE
    # Followed last straight ahead, 0.6 m off; the robot drove on 0.2 m: in reach.
    ahead = Sighting(fruit_box((0.6, 0.0, 0.04), pose), CameraIntrinsics(320, 240, 80.0),
                     pose, 0.6 - MOUNT.lidar_forward_m - 0.04)
    bb.set(keys.TRACK, _Track(None, ahead))
    bb.set(keys.POSE, np.array([0.2, 0.0, 0.0]))
    assert _tick(CheckReach([TABLE])) is Status.SUCCESS
    # The same, but the robot has turned 35 degrees away since: not ahead, not in reach.
    bb.set(keys.POSE, np.array([0.2, 0.0, math.radians(-35)]))
    assert _tick(CheckReach([TABLE])) is Status.FAILURE
    # Ahead, but the laser's range in its box makes it a metre wide (a tracker's box that
    # slid onto the wall behind): the approach's stop decides.
    slid = Sighting(Box(140, 100, 40, 40), CameraIntrinsics(320, 240, 80.0), pose, 4.1)
    bb.set(keys.TRACK, _Track(None, slid))
    bb.set(keys.POSE, np.array([0.2, 0.0, 0.0]))
    assert _tick(CheckReach([TABLE])) is Status.SUCCESS


def test_check_reach_fails_where_something_nearer_stopped_the_approach():
    from behaviours.approach import Stop, StopReason
    from behaviours.track import Sighting

    # Followed last 0.5 m ahead, lost close up; the last stretch stopped 0.03 m from the
    # lidar at another fruit beside the line: the followed one is not what the robot is at.
    pose = (0.0, 0.0, 0.0)
    last = Sighting(fruit_box((0.5, 0.0, 0.04), pose), CameraIntrinsics(320, 240, 80.0), pose,
                    0.5 - MOUNT.lidar_forward_m - 0.04)
    bb = _blackboard(pose, None)
    bb.set(keys.TRACK, _Track(None, last))
    bb.set(keys.STOP, Stop(StopReason.BY_LASER, 0.03))
    assert _tick(CheckReach([TABLE])) is Status.FAILURE
    assert bb.get(keys.SUPPORT) is None and bb.get(keys.OUTCOME) is None
    # The same stop at the followed fruit's near side: in reach.
    bb.set(keys.STOP, Stop(StopReason.BY_LASER, 0.5 - MOUNT.lidar_forward_m - 0.04))
    assert _tick(CheckReach([TABLE])) is Status.SUCCESS


def test_check_reach_fails_for_a_fruit_deep_on_the_table_and_says_where_it_is():
    pose = (1.6, 0.0, 0.0)
    bb = _blackboard(pose, fruit_box((2.5, 0.0, TABLE.height_m + 0.04), pose))
    assert _tick(CheckReach([TABLE])) is Status.FAILURE
    where = bb.get(keys.SUPPORT)
    assert where.support is TABLE and where.xy == pytest.approx((2.5, 0.0), abs=0.05)
    assert bb.get(keys.OUTCOME) is None
    # The last check, after going round, declares it out of reach.
    assert _tick(CheckReach([TABLE], declare=True)) is Status.FAILURE
    assert bb.get(keys.OUTCOME).kind == "out_of_reach"


def test_check_reach_takes_a_fruit_at_the_tables_edge_in_front():
    pose = (1.65, 0.0, 0.0)  # the centre 0.35 m from the edge
    bb = _blackboard(pose, fruit_box((2.05, 0.0, TABLE.height_m + 0.04), pose))
    assert _tick(CheckReach([TABLE])) is Status.SUCCESS
    assert bb.get(keys.SUPPORT).support is TABLE


class _Stack:
    def __init__(self, grid):
        self.costmap = inflate(grid)


def _grid_with_table_by_a_wall():
    occ = np.zeros((80, 80), np.uint8)  # 4 x 4 m at 5 cm from (0, -2)
    grid = OccupancyGrid(occ.astype(np.int8), 0.05, (0.0, -2.0))
    cells = grid.occupied.copy()
    for x, y in [(x, y) for x in np.arange(2.0, 2.8, 0.025) for y in np.arange(-0.6, 0.6, 0.025)]:
        r, c = grid.world_to_cell(x, y)
        cells[r, c] = True
    cells[:, grid.world_to_cell(2.85, 0.0)[1]:] = True  # a wall just east of the table
    return OccupancyGrid(np.where(cells, 100, 0).astype(np.int8), 0.05, (0.0, -2.0))


def test_plan_reach_picks_the_free_side_or_declares_out_of_reach():
    from perception.support import OnSupport

    pose = (1.6, 0.0, 0.0)
    stack = _Stack(_grid_with_table_by_a_wall())
    bb = _blackboard(pose, None, OnSupport(TABLE, (2.5, 0.45)))
    bb.set(keys.PLANNER, stack)
    bb.register_key(keys.REACH, access=Access.READ)
    assert _tick(PlanReach()) is Status.SUCCESS
    assert bb.get(keys.REACH).side == "north"  # the east side is against the wall
    bb.set(keys.SUPPORT, OnSupport(TABLE, (2.4, 0.0)))
    assert _tick(PlanReach()) is Status.FAILURE
    outcome = bb.get(keys.OUTCOME)
    assert outcome.kind == "out_of_reach" and "0.58 m" in outcome.reason


def test_the_camera_mount_is_the_robots_urdf():
    import xml.etree.ElementTree as ET
    from pathlib import Path

    urdf = ET.parse(Path(__file__).resolve().parents[1] / "sim_world/assets/robot.urdf")
    joints = {j.get("name"): j.find("origin") for j in urdf.getroot().iter("joint")}
    cx, _, cz = map(float, joints["camera_joint"].get("xyz").split())
    pitch = float(joints["camera_joint"].get("rpy").split()[1])
    lidar_x = float(joints["lidar_joint"].get("xyz").split()[0])
    assert (MOUNT.forward_m, MOUNT.height_m, MOUNT.pitch_rad, MOUNT.lidar_forward_m) == (
        pytest.approx(cx), pytest.approx(cz), pytest.approx(pitch), pytest.approx(lidar_x))


def test_the_simulators_camera_puts_a_fruit_on_its_table():
    from perception.geometry import box_extent
    from sim_world.house import DEFAULT_HOUSE
    from sim_world.scenario import scenario_from_dict
    from sim_world.world import World

    tables = [Support(f.name, (f.footprint.x_min_m, f.footprint.y_min_m, f.footprint.x_max_m,
                               f.footprint.y_max_m), f.height_m)
              for f in DEFAULT_HOUSE.furniture if f.is_support]
    fruit = {"kind": "orange", "variant": "fresh", "room": "kitchen", "support": "table",
             "position": [9.6, 2.45]}
    # Where the approach stops and decides: 0.4 m out from the table (far off, where the ray
    # grazes the top, a pixel moves the point by decimetres).
    scenario = scenario_from_dict({"seed": 3, "robot": {"start": [8.75, 2.3, 0.0]},
                                   "objects": [fruit]}, "<test>", DEFAULT_HOUSE)
    with World(scenario) as world:
        world.step_seconds(0.5)  # settled on its wheels and casters
        _, boxes = world.fruit_boxes()
        scan, frame = world.robot.scan(), world.robot.camera()
        k = frame.intrinsics
        box = Box(*boxes[0])
        extent = box_extent(box, k.fx_px, k.fy_px, k.cx_px, scan.angles_rad, scan.ranges_m)
        seen = place_object(box, k, MOUNT,
                            world.robot_pose(), extent.range_m, tables, k.height_px)
    assert seen.place is Place.SUPPORT and seen.on.support.name == "kitchen table"
    assert seen.on.xy == pytest.approx((9.6, 2.45), abs=0.05)


def test_check_reach_leaves_a_lead_behind_a_table_for_the_next_search():
    from navigation.search_places import PlaceKind, search_places

    near = (1.5, 1.0, math.pi / 2)
    bb = _blackboard(near, fruit_box((1.5, 3.3, 0.04), near))
    bb.register_key(keys.LEAD, access=Access.READ)
    ranges = np.full(181, 5.0, np.float32)
    ranges[60:121] = 1.53 - 1.0 - MOUNT.lidar_forward_m  # the low table's pedestal
    bb.set(keys.SCAN, LaserScan(ranges, -math.pi / 2, math.pi / 2, math.radians(1), 0.02, 30,
                                0.0))
    assert _tick(CheckReach([LOW])) is Status.FAILURE
    lead = bb.get(keys.LEAD)
    assert lead == pytest.approx((1.5, 3.3), abs=0.1)
    places = search_places([(0.0, 0.0), (3.0, 0.0)], (1.0, 1.0), lead)
    assert places[0].kind is PlaceKind.LEAD and places[0].xy_m == lead
    assert places[1].kind is PlaceKind.HERE
