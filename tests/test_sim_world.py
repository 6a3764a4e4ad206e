import math

import numpy as np
import pytest

from sim_world.scenario import load_scenario, scenario_from_dict
from sim_world.world import Lighting, World

pytestmark = pytest.mark.sim


def _kitchen(randomise, seed=5, support="floor", position=(7.0, 2.8)):
    return scenario_from_dict({
        "seed": seed, "robot": {"start": [6.0, 2.0, 0.0]},
        "objects": [{"kind": "apple", "variant": "red", "room": "kitchen", "support": support,
                     "position": list(position)}],
        "lighting": {"randomise": randomise},
    })


def test_lighting_and_colours_randomise_per_seed_and_repeat_for_a_seed():
    with World(_kitchen(False)) as world:
        plain = world.robot.camera().rgb
        assert world.lighting == Lighting()
    with World(_kitchen(True)) as a, World(_kitchen(True)) as b, World(_kitchen(True, 6)) as c:
        assert a.lighting == b.lighting != c.lighting
        img_a, img_b, img_c = (w.robot.camera().rgb for w in (a, b, c))
    np.testing.assert_array_equal(img_a, img_b)
    assert np.abs(img_a.astype(int) - plain).mean() > 3
    assert np.abs(img_a.astype(int) - img_c).mean() > 3


def test_fruit_on_a_table_rests_on_its_top_and_the_lidar_sees_the_table_not_the_fruit():
    scenario = _kitchen(False, support="table", position=(9.3, 2.0))
    with World(scenario) as world:
        (obj,) = world.objects
        assert obj.centre_z_m == pytest.approx(0.75 + obj.asset.half_extents_m[2])
        scan = world.robot.scan()
        _, ids = world.ground_truth_frame()
    table = next(f for f in scenario.layout.furniture if f.name == "kitchen table")
    pedestal_x = min(p.footprint.x_min_m for p in table.parts if p.z_min_m < 0.025)
    assert abs(scan.ranges_m[90] - (pedestal_x - 6.17)) < 0.03  # the table's pedestal
    assert (ids == 0).sum() > 10  # the camera sees the apple on the table


def test_objects_keep_scenario_identity_and_ground_truth_pose():
    scenario = load_scenario()
    with World(scenario) as world:
        for obj, placed in zip(world.objects, scenario.placed, strict=True):
            assert obj.placed == placed
            pos, _ = world.client.getBasePositionAndOrientation(obj.body)
            assert pos[:2] == pytest.approx((placed.x_m, placed.y_m))
        x, y, yaw = world.robot_pose()
    assert (x, y) == pytest.approx(scenario.robot_start[:2], abs=0.01)
    assert yaw == pytest.approx(math.radians(scenario.robot_start[2]), abs=0.01)


def test_close_is_idempotent_and_odometry_starts_at_zero():
    world = World(load_scenario())
    odo = world.robot.odometry()
    assert (odo.x_m, odo.y_m, odo.yaw_rad, odo.stamp_s) == (0.0, 0.0, 0.0, 0.0)
    world.close()
    world.close()


def _faulty(faults, obstacles=()):
    return scenario_from_dict({
        "seed": 5, "robot": {"start": [6.0, 2.0, 0.0]},
        "objects": [{"kind": "apple", "variant": "red", "room": "kitchen",
                     "position": [8.5, 3.0]}],
        "obstacles": list(obstacles), "faults": faults,
    })


def test_the_world_fires_faults_at_their_times_and_logs_them():
    scenario = _faulty([
        {"kind": "scan_dropout", "at_s": 0.2, "duration_s": 0.3, "rate": 1.0},
        {"kind": "kidnap", "at_s": 0.6, "dx_m": 0.5, "dy_m": 0.0, "dyaw_deg": 90.0},
        {"kind": "move_object", "at_s": 0.7, "object": 0, "position": [8.0, 1.2]},
        {"kind": "bump", "at_s": 0.8, "dx_m": 0.0, "dy_m": -5.0},
    ])
    with World(scenario) as world:
        world.step_seconds(0.3)
        assert np.isnan(world.robot.scan().ranges_m).all()
        world.step_seconds(0.25)
        assert np.isfinite(world.robot.scan().ranges_m).all()
        odometry_before = world.robot.odometry()
        world.step_seconds(0.1)
        x, y, yaw = world.robot_pose()
        assert abs(x - 6.5) < 0.02 and abs(y - 2.0) < 0.02 and abs(yaw - math.pi / 2) < 0.05
        assert abs(world.robot.odometry().x_m - odometry_before.x_m) < 0.01  # not told
        world.step_seconds(0.1)
        moved = world.objects[0]
        assert (moved.placed.x_m, moved.placed.y_m) == (8.0, 1.2)
        position = world.client.getBasePositionAndOrientation(moved.body)[0]
        assert abs(position[0] - 8.0) < 1e-6 and abs(position[1] - 1.2) < 1e-6
        world.step_seconds(0.1)
        # The bump would put it through the outer wall: it stops at the last free pose.
        bumped = next(e for e in world.fault_log if e["fault"] == "bump")
        assert bumped["adjusted"] and world.free_for_robot(*world.robot_pose()[:2])
        kinds = [(e["fault"], "ended_s" in e) for e in world.fault_log]
        assert kinds == [("scan_dropout", False), ("scan_dropout", True), ("kidnap", False),
                         ("move_object", False), ("bump", False)]


def test_a_slipping_wheel_moves_the_base_less_than_the_encoders_count():
    scenario = _faulty([{"kind": "wheel_slip", "at_s": 0.0, "duration_s": 10.0, "factor": 0.5}],
                       obstacles=[{"size": [0.4, 0.4, 0.4], "position": [7.5, 3.5]}])
    with World(scenario) as world:
        assert len(world.obstacle_bodies) == 1
        world.step(1)
        world.robot.drive(0.3, 0.0)
        world.step_seconds(2.0)
        moved = world.robot_pose()[0] - 6.0
        counted = world.robot.odometry().x_m
        assert 0.2 < moved < 0.45 and 1.6 < counted / moved < 2.4


def test_the_world_counts_driven_metres_and_separate_collisions_but_not_teleports():
    scenario = _faulty([{"kind": "kidnap", "at_s": 8.6, "dx_m": 0.0, "dy_m": 1.0}],
                       obstacles=[{"size": [0.3, 1.0, 0.5], "position": [6.8, 2.0]}])
    with World(scenario) as world:
        world.step(1)
        world.robot.drive(0.3, 0.0)
        for _ in range(40):  # 4 s at 10 Hz: into the box and pressing on
            world.step(24)
        pressed = world.robot_pose()[0] - 6.0
        assert world.collisions == 1
        assert abs(world.path_length_m - pressed) < 0.05
        world.robot.drive(-0.3, 0.0)
        world.step_seconds(1.5)
        world.robot.drive(0.3, 0.0)
        for _ in range(30):  # backed off; into it again
            world.step(24)
        assert world.collisions == 2
        driven = world.path_length_m
        world.robot.drive(0.0, 0.0)
        world.step_seconds(0.5)  # the kidnap moves it 1 m: not driven
        assert world.fault_log and world.path_length_m - driven < 0.05


def test_free_cells_agree_with_the_footprint_test():
    scenario = _faulty([], obstacles=[{"size": [0.6, 0.3, 0.5], "position": [7.5, 3.5],
                                       "yaw": 30.0}])
    with World(scenario) as world:
        free, xs, ys = world.free_cells(0.1)
        rng = np.random.default_rng(3)
        for r, c in zip(rng.integers(0, free.shape[0], 300), rng.integers(0, free.shape[1], 300),
                        strict=True):
            assert free[r, c] == world.free_for_robot(xs[r, c], ys[r, c])
        assert not free[35, 75] and abs(xs[35, 75] - 7.55) < 1e-9  # the obstacle's centre
