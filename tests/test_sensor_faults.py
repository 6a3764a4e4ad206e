"""Sensor faults with a fake robot: judged blind, wheels held, the mission ended in time."""

import numpy as np
import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.motion import DriveOnHeading
from behaviours.report import SensorGuard
from behaviours.sensors import Camera2BB, SensorHealth
from sim_world.interface import LaserScan
from tests.fakes import FakeRobot


class FaultyRobot(FakeRobot):
    """A fake whose laser loses a share of its beams and whose camera may give nothing."""

    def __init__(self, lost_beams=0.0, frames_come=True, **kwargs):
        super().__init__(**kwargs)
        self.lost_beams = lost_beams
        self.frames_come = frames_come

    def scan(self):
        scan = super().scan()
        ranges = scan.ranges_m.copy()
        ranges[: round(self.lost_beams * len(ranges))] = np.nan
        return LaserScan(ranges, scan.angle_min_rad, scan.angle_max_rad,
                         scan.angle_increment_rad, scan.range_min_m, scan.range_max_m,
                         scan.stamp_s)

    def camera(self, zoom=1.0):
        return super().camera(zoom) if self.frames_come else None


def _sensors(robot):
    camera = Camera2BB()
    camera.setup(robot=robot)
    health = SensorHealth(camera)
    bb = py_trees.blackboard.Client(name="test")
    for key in (keys.SCAN, keys.TIME_S, keys.ODOMETRY, keys.CAMERA_REQUEST):
        bb.register_key(key, access=Access.WRITE)
    for key in (keys.FAULT, keys.FAULT_SINCE_S):
        bb.register_key(key, access=Access.READ)

    def tick():
        bb.set(keys.SCAN, robot.scan())
        bb.set(keys.TIME_S, robot.t)
        bb.set(keys.ODOMETRY, robot.odometry())
        camera.tick_once()
        health.tick_once()

    return bb, tick


def test_a_laser_whose_beams_read_nothing_is_blind_past_half_and_the_wheels_hold():
    robot = FaultyRobot(lost_beams=0.4)
    bb, sense = _sensors(robot)
    drive = DriveOnHeading("Drive", keys.TEXT, lambda _: 2.0, speed_mps=0.3)
    drive.setup(robot=robot)
    bb.register_key(keys.TEXT, access=Access.WRITE)
    bb.set(keys.TEXT, "two metres")
    sense()
    drive.tick_once()
    robot.step()
    assert bb.get(keys.FAULT) is None and robot.commands[-1][0] > 0  # 40 %: still sees
    assert robot.scan().ahead_m() == 5.0  # the lost beams are left out, not read as near
    robot.lost_beams = 0.6
    sense()
    drive.tick_once()
    assert bb.get(keys.FAULT).startswith("laser blind") and bb.get(keys.FAULT_SINCE_S) == robot.t
    assert robot.commands[-1] == (0.0, 0.0) and drive.status == Status.RUNNING
    robot.lost_beams = 0.0
    sense()
    drive.tick_once()
    assert bb.get(keys.FAULT) is None and robot.commands[-1][0] > 0  # cleared: it drives on


def test_a_camera_that_gives_no_frames_is_a_fault_once_some_were_missed():
    robot = FaultyRobot(frames_come=False)
    bb, sense = _sensors(robot)
    bb.set(keys.CAMERA_REQUEST, 1.0)
    for k in range(5):
        sense()
        robot.step()
        assert (bb.get(keys.FAULT) is None) == (k < 4)  # the request stays until one comes
    assert bb.get(keys.FAULT).startswith("camera gives no frames")
    robot.frames_come = True
    sense()
    assert bb.get(keys.FAULT) is None and bb.get(keys.CAMERA_REQUEST) is None


def _guarded(limit_s=30.0):
    child = py_trees.behaviours.Running(name="Steps")
    guard = SensorGuard(child, limit_s)
    bb = py_trees.blackboard.Client(name="faults")
    for key in (keys.FAULT, keys.FAULT_SINCE_S, keys.TIME_S):
        bb.register_key(key, access=Access.WRITE)
    bb.register_key(keys.OUTCOME, access=Access.READ)
    bb.set(keys.FAULT, None)
    bb.set(keys.FAULT_SINCE_S, None)
    return guard, child, bb


def test_a_fault_ends_the_mission_only_once_it_has_lasted_its_limit():
    guard, child, bb = _guarded()
    bb.set(keys.TIME_S, 5.0)
    guard.tick_once()
    assert guard.status == Status.RUNNING
    bb.set(keys.FAULT, "laser blind: 100% of its beams read nothing")
    bb.set(keys.FAULT_SINCE_S, 5.0)
    for t in (6.0, 20.0, 34.9):  # shorter than the limit: nothing changes
        bb.set(keys.TIME_S, t)
        guard.tick_once()
        assert guard.status == Status.RUNNING and bb.get(keys.OUTCOME) is None
    bb.set(keys.TIME_S, 35.0)
    guard.tick_once()
    assert guard.status == Status.FAILURE and child.status == Status.INVALID
    outcome = bb.get(keys.OUTCOME)
    assert outcome.kind == "failed" and outcome.reason.startswith("sensor fault: laser blind")


def test_a_fault_that_clears_restarts_the_count():
    guard, _, bb = _guarded(limit_s=10.0)
    for t, fault in ((0.0, "laser blind: x"), (8.0, None), (9.0, "laser blind: x"),
                     (18.5, "laser blind: x")):
        bb.set(keys.TIME_S, t)
        bb.set(keys.FAULT, fault)
        if fault is None:
            bb.set(keys.FAULT_SINCE_S, None)
        elif t in (0.0, 9.0):
            bb.set(keys.FAULT_SINCE_S, t)
        guard.tick_once()
        assert guard.status == Status.RUNNING, t
