"""Motion primitives on the wheel odometry: turn to a heading, drive a distance, back up.

After Nav2's Spin, DriveOnHeading and BackUp: each is one small behaviour whose goal comes
from a blackboard key (``key``, read through ``pick``), so a subtree of them shows its legs
in every snapshot. They go by the odometry, which is smooth over the few metres of a
manoeuvre where the localiser's estimate may jump, and stop the wheels however they end.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from py_trees.common import Access, Status

from behaviours import keys
from behaviours.sensors import _DrivingBehaviour

TURN_TOLERANCE_RAD = math.radians(3.0)


def turn_rate(error_rad: float, max_radps: float) -> float:
    """The turn rate towards a heading ``error_rad`` away: twice the error, capped."""
    return max(-max_radps, min(max_radps, 2.0 * error_rad))


def map_to_odometry(goal: Any, pose: tuple[float, float, float],
                    odometry: tuple[float, float, float]) -> Any:
    """A map-frame heading (float) or point ((x, y)) in the odometry frame.

    ``pose`` (the estimate) and ``odometry`` are where the robot is now in either frame.
    """
    turn = odometry[2] - pose[2]
    if isinstance(goal, float | int):
        return float(goal) + turn
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    return (odometry[0] + dx * math.cos(turn) - dy * math.sin(turn),
            odometry[1] + dx * math.sin(turn) + dy * math.cos(turn))


class _OdometryMotion(_DrivingBehaviour):
    """A primitive whose goal is ``pick(value of key)``, read when it starts.

    With ``in_map`` the goal is in the map frame and is carried into the odometry frame, by
    the pose estimate, when it starts.
    """

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 in_map: bool = False) -> None:
        super().__init__(name)
        self.key, self.pick, self.in_map = key, pick, in_map
        self.goal: Any = None
        for k in (key, keys.ODOMETRY, keys.SCAN, *((keys.POSE,) if in_map else ())):
            self.bb.register_key(k, access=Access.READ)

    def initialise(self) -> None:
        """Take the goal."""
        self.goal = self.pick(self.bb.get(self.key))
        if self.in_map:
            x, y, yaw = (float(v) for v in self.bb.get(keys.POSE))
            self.goal = map_to_odometry(self.goal, (x, y, yaw), self._odometry())



class TurnTo(_OdometryMotion):
    """Turn in place to a heading (a float, radians) or to face a point ((x, y), metres).

    Args:
        key: Blackboard key the goal comes from; ``pick`` maps its value to the goal.
        turn_radps: Largest turn rate (the rate is twice the heading error, capped).
        tolerance_rad: SUCCESS within this of the goal heading.
        in_map: The goal is in the map frame (see :class:`_OdometryMotion`).

    Blackboard variables:
        ``key`` [r], /sensors/odometry [r], /localisation/pose [r] (``in_map``)
    """

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 turn_radps: float = 0.4, tolerance_rad: float = TURN_TOLERANCE_RAD,
                 in_map: bool = False) -> None:
        super().__init__(name, key, pick, in_map)
        self.turn_radps, self.tolerance_rad = turn_radps, tolerance_rad

    def update(self) -> Status:
        """RUNNING while turning; SUCCESS facing the goal."""
        x, y, yaw = self._odometry()
        heading = (float(self.goal) if isinstance(self.goal, float | int)
                   else math.atan2(self.goal[1] - y, self.goal[0] - x))
        error = math.remainder(heading - yaw, math.tau)
        if abs(error) <= self.tolerance_rad:
            self._drive(0.0, 0.0)
            self.feedback_message = "facing it"
            return Status.SUCCESS
        self._drive(0.0, turn_rate(error, self.turn_radps))
        self.feedback_message = f"turning, {math.degrees(error):+.0f} deg to go"
        return Status.RUNNING


class DriveOnHeading(_OdometryMotion):
    """Drive straight a distance (metres, from ``pick``), stopping short of what is ahead.

    Args:
        key: Blackboard key the distance comes from; ``pick`` maps its value to it, or to a
            point ((x, y)): the distance is then the point's from where the drive starts
            (the robot faces it already).
        speed_mps: Forward speed (negative: backwards).
        clear_m: Stop short (SUCCESS) when the laser ahead reads this or less; None: never
            (a robot backing up does not look behind).
        in_map: A point is in the map frame (see :class:`_OdometryMotion`).
        limit_m: FAILURE, without moving, where the distance is longer than this (a point
            that far is of a pose estimate gone wrong).

    Blackboard variables:
        ``key`` [r], /sensors/odometry [r], /sensors/scan [r], /localisation/pose [r]
        (``in_map``)
    """

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 speed_mps: float = 0.2, clear_m: float | None = 0.375,
                 in_map: bool = False, limit_m: float = math.inf) -> None:
        super().__init__(name, key, pick, in_map)
        self.speed_mps, self.clear_m, self.limit_m = speed_mps, clear_m, limit_m
        self.start_xy: tuple[float, float] | None = None

    def initialise(self) -> None:
        """Take the distance; measure from here."""
        super().initialise()
        x, y, _ = self._odometry()
        self.start_xy = (x, y)
        if not isinstance(self.goal, float | int):
            self.goal = math.dist(self.start_xy, self.goal)

    def update(self) -> Status:
        """RUNNING while driving; SUCCESS after the distance or short of an obstacle."""
        assert self.start_xy is not None
        if float(self.goal) > self.limit_m:
            self._drive(0.0, 0.0)
            self.feedback_message = f"{float(self.goal):.2f} m is over {self.limit_m:.2f} m"
            return Status.FAILURE
        x, y, _ = self._odometry()
        done = math.dist((x, y), self.start_xy)
        blocked = self.clear_m is not None and self.bb.get(keys.SCAN).ahead_m() <= self.clear_m
        if done >= float(self.goal) or blocked:
            self._drive(0.0, 0.0)
            self.feedback_message = f"drove {done:.2f} m" + (", blocked ahead" if blocked else "")
            return Status.SUCCESS
        self._drive(self.speed_mps, 0.0)
        self.feedback_message = f"{done:.2f} of {float(self.goal):.2f} m"
        return Status.RUNNING


class BackUp(DriveOnHeading):
    """Reverse a distance (metres, from ``pick``) at ``speed_mps``; it does not look behind."""

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 speed_mps: float = 0.2) -> None:
        super().__init__(name, key, pick, speed_mps=-abs(speed_mps), clear_m=None)
