"""The arm's behaviours and the Pick subtree, tick by tick against a fake armed robot."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.approach import ApproachConfig
from behaviours.arm import (
    ArmMove,
    CheckHeld,
    Descend,
    Hold,
    KeepHolding,
    LocateFruit,
    Release,
    StowArm,
)
from executive.tree import TreeConfig, create_root, pick
from perception.locate import GraspPoint
from perception.support import CameraMount, OnSupport, Support
from sim_world.house import DEFAULT_HOUSE
from tests.fakes import FakeArmedRobot, FakeRobot

FAKE_LIDAR = dataclasses.replace(ApproachConfig(), mount=CameraMount(lidar_forward_m=0.0))
"""The fake robot's laser sits at its centre."""


@pytest.fixture
def bb():
    py_trees.blackboard.Blackboard.clear()
    client = py_trees.blackboard.Client(name="test")
    for key in (keys.GRASP, keys.HOLD, keys.TRACK, keys.SUPPORT, keys.KIND, keys.SCAN,
                keys.CAMERA, keys.ODOMETRY, keys.POSE, keys.OUTCOME, keys.MATCH):
        client.register_key(key, access=Access.WRITE)
    client.set(keys.SUPPORT, None)
    client.set(keys.KIND, "orange")
    client.set(keys.MATCH, None)
    yield client
    py_trees.blackboard.Blackboard.clear()


class _NoBox:
    """A track that never has the fruit in the frame (the fake camera has no depth anyway)."""

    sighting = None

    def follow(self, frame, scan):
        return None

    refind = follow


def _run(behaviour, robot, bb, ticks=300):
    """Tick with fresh sensors until it ends; its last status."""
    for _ in range(ticks):
        bb.set(keys.SCAN, robot.scan())
        bb.set(keys.ODOMETRY, robot.odometry())
        bb.set(keys.POSE, np.array([robot.x, robot.y, robot.yaw]))
        bb.set(keys.CAMERA, robot.camera())
        behaviour.tick_once()
        robot.step()
        if behaviour.status in (Status.SUCCESS, Status.FAILURE):
            break
    return behaviour.status


def _over_the_fruit(robot, hover_m=0.1):
    x, y, top, _ = robot.fruit
    robot.tip = robot.target = (x, y, top + hover_m)


def _sealed(robot):
    """The fake with the suction on and a fruit held."""
    robot.suction(True)
    robot.holding = True
    return robot


def test_an_arm_behaviour_needs_a_robot_with_an_arm():
    with pytest.raises(KeyError, match="ArmedRobot"):
        StowArm().setup(robot=FakeRobot())


def test_descend_stops_on_the_touch_and_records_where(bb):
    robot = FakeArmedRobot(fruit=(0.45, 0.02, 0.08, 0.04))
    _over_the_fruit(robot)
    bb.set(keys.GRASP, GraspPoint(0.45, 0.02, 0.08, 0.0, 100))
    descend = Descend()
    descend.setup(robot=robot)
    assert _run(descend, robot, bb) == Status.SUCCESS
    hold: Hold = bb.get(keys.HOLD)
    assert hold.touch_m[2] == pytest.approx(0.08, abs=0.011)
    assert hold.height_m == pytest.approx(0.08, abs=0.011)
    assert robot.suction_on and robot.holding


def test_descend_gives_up_below_the_expected_top_with_no_touch(bb):
    robot = FakeArmedRobot(fruit=None)
    robot.tip = robot.target = (0.45, 0.0, 0.18)
    bb.set(keys.GRASP, GraspPoint(0.45, 0.0, 0.08, 0.0, 100))
    descend = Descend()
    descend.setup(robot=robot)
    assert _run(descend, robot, bb) == Status.FAILURE
    assert min(z for _, _, z in robot.moves) == pytest.approx(0.08 - 0.05)
    assert bb.get(keys.HOLD) is None


def test_check_held_reads_the_vacuum_sensor_and_lets_go_when_empty(bb):
    robot = _sealed(FakeArmedRobot())
    check = CheckHeld()
    check.setup(robot=robot)
    assert _run(check, robot, bb) == Status.SUCCESS
    robot.holding = False
    check = CheckHeld(why="slipped")
    check.setup(robot=robot)
    assert _run(check, robot, bb) == Status.FAILURE
    assert not robot.suction_on and check.feedback_message == "slipped"


def test_keep_holding_runs_while_sealed_and_fails_on_a_drop(bb):
    robot = _sealed(FakeArmedRobot())
    keep = KeepHolding(why="dropped it on the way")
    keep.setup(robot=robot)
    assert _run(keep, robot, bb, ticks=5) == Status.RUNNING
    robot.holding = False
    assert _run(keep, robot, bb, ticks=5) == Status.FAILURE and not robot.suction_on


def test_release_waits_for_the_seal_to_go(bb):
    robot = _sealed(FakeArmedRobot())
    release = Release()
    release.setup(robot=robot)
    assert _run(release, robot, bb) == Status.SUCCESS and not robot.suction_on


def test_a_move_out_of_reach_fails_where_it_leaves_the_reach_and_goes_no_further(bb):
    robot = FakeArmedRobot()
    move = ArmMove("Far", lambda bb, state: (1.5, 0.0, 0.1))
    move.setup(robot=robot)
    assert _run(move, robot, bb) == Status.FAILURE
    assert all(math.dist(m, robot.SHOULDER_M) <= robot.reach_m for m in robot.moves)


@pytest.mark.parametrize("at_least_m", [None, 0.05])
def test_a_lift_goes_as_high_as_the_arm_reaches_if_that_is_far_enough(bb, at_least_m):
    robot = FakeArmedRobot(reach_m=0.41)  # from (0.5, 0, 0.6), up to about 0.7 m
    robot.tip = robot.target = (0.5, 0.0, 0.6)
    lift = ArmMove("Lift", lambda bb, state: (0.5, 0.0, 0.75), at_least_m=at_least_m)
    lift.setup(robot=robot)
    status = _run(lift, robot, bb)
    if at_least_m is None:
        assert status == Status.FAILURE
    else:
        assert status == Status.SUCCESS and 0.65 <= robot.tip[2] <= 0.7


def test_a_straight_move_steps_along_the_line(bb):
    robot = FakeArmedRobot()
    robot.tip = robot.target = (0.2, 0.0, 0.6)
    move = ArmMove("Over", lambda bb, state: (0.45, 0.0, 0.3))
    move.setup(robot=robot)
    assert _run(move, robot, bb) == Status.SUCCESS
    assert len(robot.moves) >= 20  # 0.39 m in steps of 0.02 m
    for x, _, z in robot.moves:  # on the line from (0.2, 0.6) to (0.45, 0.3)
        assert z == pytest.approx(0.6 - (x - 0.2) * 0.3 / 0.25, abs=1e-6)


def test_locate_falls_back_to_the_laser_for_a_floor_fruit_out_of_view(bb):
    robot = FakeArmedRobot(objects=((0.5, 0.05, 0.04),))
    bb.set(keys.TRACK, _NoBox())
    locate = LocateFruit(FAKE_LIDAR)
    locate.setup(robot=robot)
    assert _run(locate, robot, bb) == Status.SUCCESS
    grasp: GraspPoint = bb.get(keys.GRASP)
    assert grasp.top_m is None and grasp.below_m == 0.0
    assert math.dist((grasp.x_m, grasp.y_m), (0.5, 0.05)) < 0.02
    assert robot.commands[-1] == (0.0, 0.0)


def test_locate_backs_off_from_a_table_fruit_it_cannot_see_then_fails(bb):
    robot = FakeArmedRobot(objects=((0.5, 0.0, 0.3),))  # the table's leg, not the fruit
    bb.set(keys.TRACK, _NoBox())
    table = Support("kitchen table", (0.3, -0.5, 1.1, 0.5), 0.75)
    bb.set(keys.SUPPORT, OnSupport(table, (0.45, 0.0)))
    locate = LocateFruit()
    locate.setup(robot=robot)
    assert _run(locate, robot, bb) == Status.FAILURE
    assert min(v for v, _ in robot.commands) < 0  # it backed off first
    assert robot.x == pytest.approx(-LocateFruit.back_off_m, abs=0.02)
    assert bb.get(keys.GRASP) is None


def _pick(robot, bb):
    bb.set(keys.TRACK, _NoBox())
    bb.set(keys.OUTCOME, None)
    subtree = pick(TreeConfig(approach=FAKE_LIDAR))
    for node in subtree.iterate():
        node.setup(robot=robot)
    return _run(subtree, robot, bb, ticks=2000)


def test_pick_holds_the_fruit_up_over_the_front_of_the_base(bb):
    robot = FakeArmedRobot(fruit=(0.5, 0.05, 0.08, 0.04), objects=((0.5, 0.05, 0.04),))
    assert _pick(robot, bb) == Status.SUCCESS
    ready = TreeConfig().grasp.ready_m
    assert robot.holding and robot.tip[:2] == pytest.approx(ready[:2])
    assert robot.tip[2] >= ready[2]
    assert bb.get(keys.OUTCOME) is None


def test_pick_tries_twice_then_fails_with_the_reason(bb):
    robot = FakeArmedRobot(fruit=(0.5, 0.05, 0.08, 0.04), objects=((0.5, 0.05, 0.04),),
                           seals=False)
    assert _pick(robot, bb) == Status.FAILURE
    zs = [z for _, _, z in robot.moves]
    lowest = [b for a, b, c in zip(zs, zs[1:], zs[2:], strict=False) if a > b < c and b < 0.1]
    assert len(lowest) == 2  # it went down to the fruit and lifted, twice
    outcome = bb.get(keys.OUTCOME)
    assert outcome.kind == "failed"
    assert outcome.reason.startswith("could not pick it up, twice: CheckHeld")
    assert not robot.suction_on


def test_a_failed_attempt_that_sealed_lets_go_before_the_next_and_after_the_last(bb):
    """Holding, the arm cannot rise: each attempt fails with the fruit sealed on the cup."""
    robot = FakeArmedRobot(fruit=(0.5, 0.05, 0.08, 0.04), objects=((0.5, 0.05, 0.04),))
    suction, arm_to, set_suction = [], robot.arm_to, robot.suction
    robot.arm_to = lambda x, y, z: (not robot.holding or z <= 0.09) and arm_to(x, y, z)
    robot.suction = lambda on: (suction.append(on), set_suction(on))[1]
    assert _pick(robot, bb) == Status.FAILURE
    assert suction.count(True) == 2 and suction[-1] is False  # on for each descent, off after
    assert not robot.holding
    assert bb.get(keys.OUTCOME).reason.startswith("could not pick it up, twice: Lift")


def test_the_delivery_tree_names_each_node_once():
    root = create_root(DEFAULT_HOUSE, TreeConfig(deliver=True))
    names = [b.name for b in root.iterate()]
    for name in ("Pick", "Grasp", "LocateFruit", "Descend", "CheckHeld", "PickFailed",
                 "HeldBack", "Carry", "KeepHolding", "CarryTo", "FacePerson", "HandOver",
                 "StillHeld", "PutDown", "HoldingDown", "Release", "StowEmpty", "EmptyCup",
                 "LetGo", "Delivered"):
        assert names.count(name) == 1, name
    assert len(names) == len(set(names))
    assert "Fetched" not in names
