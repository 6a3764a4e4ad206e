import math

import numpy as np
import pytest

from behaviours.approach import ApproachConfig
from executive.scoring import REACHED_M
from sim_world.house import Box2D, Wall
from sim_world.robot import CAMERA_LINK, LIDAR_LINK
from sim_world.world import World
from tests.worlds import open_scenario

pytestmark = pytest.mark.sim


def _wall(x0, y0, x1, y1):
    return Wall(Box2D(x0, y0, x1, y1))


def test_lidar_reads_walls_at_known_distances_and_angles():
    walls = (_wall(3.0, -5.0, 3.1, 5.0), _wall(-5.0, 2.0, 5.0, 2.1))  # ahead and to the left
    with World(open_scenario(walls=walls)) as world:
        scan = world.robot.scan()
        (lx, ly, _), _ = world.link_pose(LIDAR_LINK)
    assert len(scan.ranges_m) == 181 and scan.ranges_m.dtype == np.float32
    assert scan.angle_min_rad == pytest.approx(-math.pi / 2)
    assert scan.angle_max_rad == pytest.approx(math.pi / 2)
    assert scan.angle_increment_rad == pytest.approx(math.radians(1.0))
    np.testing.assert_allclose(scan.angles_rad[[0, 90, 180]], [-math.pi / 2, 0, math.pi / 2])
    ahead = scan.ranges_m[90]
    left = scan.ranges_m[180]
    right = scan.ranges_m[0]
    assert abs(ahead - (3.0 - lx)) < 0.02
    assert abs(left - (2.0 - ly)) < 0.02  # positive angles are to the left (REP 103)
    assert right == pytest.approx(30.0)  # nothing to the right
    # Beam 45 degrees to the left meets the wall ahead or the one on the left, whichever first.
    a = math.radians(45)
    expected = min((3.0 - lx) / math.cos(a), (2.0 - ly) / math.sin(a))
    assert abs(scan.ranges_m[135] - expected) < 0.03


def test_lidar_in_open_space_reads_max_range():
    with World(open_scenario()) as world:
        scan = world.robot.scan()
    assert np.all(scan.ranges_m == np.float32(30.0))


def test_lidar_plane_cuts_a_fruit_on_the_floor():
    fruit = [{"kind": "banana", "variant": "yellow", "position": [1.0, 0.0], "yaw": 0.0}]
    with World(open_scenario(fruit)) as world:
        scan = world.robot.scan()
        (lx, _, _), _ = world.link_pose(LIDAR_LINK)
    assert scan.ranges_m[90] < 1.0 - lx + 0.05


def _fruit_pixels(world):
    _, ids = world.ground_truth_frame()
    return np.argwhere(ids == 0)


def _fruit_at_bearing(bearing_deg):
    """An orange on the floor where the camera's ray at this bearing (in its own horizontal
    plane, which is tilted down with the camera) meets the floor."""
    with World(open_scenario()) as world:
        (cx, cy, cz), quat = world.link_pose(CAMERA_LINK)
        rot = np.array(world.client.getMatrixFromQuaternion(quat)).reshape(3, 3)
    a = math.radians(bearing_deg)
    ray = rot @ np.array([math.cos(a), math.sin(a), 0.0])
    t = (cz - 0.04) / -ray[2]
    return [{"kind": "orange", "variant": "fresh",
             "position": [float(cx + t * ray[0]), float(cy + t * ray[1])]}]


def test_fruit_straight_ahead_is_centred():
    with World(open_scenario(_fruit_at_bearing(0.0))) as world:
        pixels = _fruit_pixels(world)
        frame = world.robot.camera()
    assert len(pixels) > 20
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert abs(pixels[:, 1].mean() - 160) < 3


@pytest.mark.parametrize(("bearing_deg", "visible"), [(35, True), (-35, True), (45, False),
                                                      (-45, False)])
def test_horizontal_field_of_view_is_80_degrees(bearing_deg, visible):
    with World(open_scenario(_fruit_at_bearing(bearing_deg))) as world:
        pixels = _fruit_pixels(world)
    assert (len(pixels) > 0) == visible
    if visible:  # positive bearing is to the left of the image
        assert (pixels[:, 1].mean() < 160) == (bearing_deg > 0)


def test_zoom_narrows_the_view():
    with World(open_scenario(_fruit_at_bearing(30.0))) as world:
        wide = world.robot.camera()
        _, ids = world.ground_truth_frame(zoom=2.0)
        zoomed = world.robot.camera(zoom=2.0)
    assert wide.intrinsics.hfov_deg == pytest.approx(80.0)
    assert zoomed.intrinsics.hfov_deg == pytest.approx(
        math.degrees(2 * math.atan(math.tan(math.radians(40)) / 2)))
    assert not (ids == 0).any()
    with World(open_scenario()) as world, pytest.raises(ValueError, match="zoom"):
        world.robot.camera(zoom=0.5)


def test_camera_looks_down_enough_to_keep_a_floor_fruit_at_the_safe_distance():
    # Lidar 0.4 m from the fruit, inside the approach's blind range (0.6 m), where a lost
    # track is driven on by the laser: still wholly in the frame.
    with World(open_scenario()) as world:
        (lx, _, _), _ = world.link_pose(LIDAR_LINK)
        (cx, _, cz), _ = world.link_pose(CAMERA_LINK)
    fruit = [{"kind": "apple", "variant": "red", "position": [lx + 0.4 + 0.04, 0.0]}]
    with World(open_scenario(fruit)) as world:
        pixels = _fruit_pixels(world)
    assert len(pixels) > 50
    assert pixels[:, 0].max() < 239  # not cut by the bottom edge
    assert cz > 0.75 and cx > 0.0  # above table height


def test_the_safe_distance_stops_within_reach_of_a_banana_lying_end_on():
    # Driving straight at a banana that lies along the line until the laser reads the
    # approach's safe distance leaves its centre well within the scoring's reach; at the old
    # 0.25 m it was 0.499 m off.
    fruit = [{"kind": "banana", "variant": "yellow", "position": [1.5, 0.0], "yaw": 0.0}]
    safe_m = ApproachConfig().safe_distance_m
    with World(open_scenario(fruit)) as world:
        for _ in range(200):
            if world.robot.scan().ahead_m() <= safe_m:
                break
            world.robot.drive(0.2, 0.0)
            world.step_seconds(0.1)
        world.robot.drive(0.0, 0.0)
        world.step_seconds(0.2)
        x, y, _ = world.robot_pose()
        ahead = world.robot.scan().ahead_m()
    assert safe_m - 0.04 < ahead <= safe_m
    assert math.dist((x, y), (1.5, 0.0)) <= REACHED_M - 0.04
