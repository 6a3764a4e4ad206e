"""Drive a robot to a goal with the navigation stack, without a behaviour tree.

Used by `imagine map`-style tools, the navigation benchmark and integration tests; the
fetch tree does the same through its behaviours. It reads only the robot interface (camera
not needed): odometry and laser in, velocity out. ``step`` advances the world.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from navigation.pure_pursuit import FollowStatus, PurePursuit
from navigation.stack import NavigationStack
from sim_world.interface import Robot

CONTROL_HZ = 10.0


@dataclass
class DriveResult:
    """How a drive ended."""

    status: FollowStatus | None
    sim_time_s: float
    reason: str = ""


def localise_tick(robot: Robot, stack: NavigationStack) -> tuple[np.ndarray, np.ndarray]:
    """Read odometry and laser once and update the localiser; returns the scan."""
    odo = robot.odometry()
    scan = robot.scan()
    stack.localiser.step((odo.x_m, odo.y_m, odo.yaw_rad), scan.ranges_m, scan.angles_rad,
                         odo.stamp_s)
    return scan.ranges_m, scan.angles_rad


def drive_to(robot: Robot, step: Callable[[float], None], stack: NavigationStack,
             goal_xy: tuple[float, float], timeout_s: float = 120.0,
             on_tick: Callable[[], None] | None = None) -> DriveResult:
    """Plan from the estimated pose and follow the path until arrival, a block or timeout."""
    dt = 1.0 / CONTROL_HZ
    start_t = robot.time_s()
    ranges, angles = localise_tick(robot, stack)
    pose = stack.localiser.pose
    points = stack.smoothed_path((float(pose[0]), float(pose[1])), goal_xy)
    if points is None:
        return DriveResult(None, 0.0, "no path")
    follower = PurePursuit(points, stack.follower)
    while robot.time_s() - start_t < timeout_s:
        pose = stack.localiser.pose
        v, w = follower.step((float(pose[0]), float(pose[1]), float(pose[2])), dt, ranges, angles)
        if follower.status is FollowStatus.ARRIVED:
            break
        robot.drive(v, w)
        step(dt)
        ranges, angles = localise_tick(robot, stack)
        if on_tick is not None:
            on_tick()
    else:
        robot.drive(0.0, 0.0)
        return DriveResult(follower.status, robot.time_s() - start_t, "timeout")
    robot.drive(0.0, 0.0)
    return DriveResult(follower.status, robot.time_s() - start_t)
