import math

import numpy as np
import pytest

from sim_world.world import World
from tests.worlds import open_scenario

pytestmark = pytest.mark.sim


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_straight_drive_moves_the_commanded_distance():
    with World(open_scenario()) as world:
        x0, y0, _ = world.robot_pose()
        world.robot.drive(0.3, 0.0)
        world.step_seconds(3.0)
        x1, y1, _ = world.robot_pose()
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.9, rel=0.10)


def test_turn_in_place_turns_the_commanded_angle():
    with World(open_scenario()) as world:
        x0, y0, yaw0 = world.robot_pose()
        world.robot.drive(0.0, 0.5)
        world.step_seconds(2.0)
        x1, y1, yaw1 = world.robot_pose()
    assert _wrap(yaw1 - yaw0) == pytest.approx(1.0, rel=0.10)
    assert math.hypot(x1 - x0, y1 - y0) < 0.05


def test_arc_follows_v_and_w():
    v, w, t = 0.3, 0.3, 3.0
    with World(open_scenario()) as world:
        world.robot.drive(v, w)
        world.step_seconds(t)
        x, y, yaw = world.robot_pose()
    r = v / w
    ex, ey = r * math.sin(w * t), r * (1 - math.cos(w * t))
    assert math.hypot(x - ex, y - ey) < 0.1 * v * t
    assert _wrap(yaw) == pytest.approx(w * t, rel=0.10)


def test_speed_commands_are_clipped_and_checked():
    with World(open_scenario()) as world:
        world.robot.drive(5.0, -9.0)
        assert world.robot.command == (0.8, -2.5)
        with pytest.raises(ValueError, match="finite"):
            world.robot.drive(float("nan"), 0.0)


def test_odometry_tracks_but_drifts_over_5_m():
    with World(open_scenario(seed=4)) as world:
        world.robot.drive(0.4, 0.0)
        world.step_seconds(12.5)
        world.robot.drive(0.0, 0.0)
        world.step_seconds(0.5)
        x, y, _ = world.robot_pose()
        odo = world.robot.odometry()
    travelled = math.hypot(x, y)
    assert travelled > 4.5
    error = math.hypot(odo.x_m - x, odo.y_m - y)  # odom frame starts at the start pose (0, 0, 0)
    assert 0.0 < error < 0.03 * travelled
    assert odo.x_m != x


def test_odometry_reports_the_twist():
    with World(open_scenario()) as world:
        world.robot.drive(0.3, 0.0)
        world.step_seconds(2.0)
        odo = world.robot.odometry()
    assert odo.linear_mps == pytest.approx(0.3, rel=0.1)
    assert abs(odo.angular_radps) < 0.05
    assert odo.stamp_s == pytest.approx(2.0)


def _record(scenario):
    out = []
    with World(scenario) as world:
        for v, w in ((0.3, 0.0), (0.0, 0.8), (0.2, -0.4)):
            world.robot.drive(v, w)
            world.step_seconds(1.0)
            odo = world.robot.odometry()
            out.append((world.robot.scan().ranges_m.copy(), world.robot.camera().rgb.copy(),
                        np.array([odo.x_m, odo.y_m, odo.yaw_rad])))
    return out


def test_same_scenario_and_seed_give_identical_sensor_data():
    from sim_world.scenario import load_scenario

    scenario = load_scenario()
    first, second = _record(scenario), _record(scenario)
    for (s1, c1, o1), (s2, c2, o2) in zip(first, second, strict=True):
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(c1, c2)
        np.testing.assert_array_equal(o1, o2)
    other = _record(scenario.with_seed(scenario.seed + 1))
    assert not np.array_equal(first[0][0], other[0][0])  # noise follows the seed
