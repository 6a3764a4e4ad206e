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


class _OdometryMotion(_DrivingBehaviour):
    """A primitive whose goal is ``pick(value of key)``, read when it starts."""

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any]) -> None:
        super().__init__(name)
        self.key, self.pick = key, pick
        self.goal: Any = None
        for k in (key, keys.ODOMETRY, keys.SCAN):
            self.bb.register_key(k, access=Access.READ)

    def initialise(self) -> None:
        """Take the goal."""
        self.goal = self.pick(self.bb.get(self.key))



class TurnTo(_OdometryMotion):
    """Turn in place to a heading (a float, radians) or to face a point ((x, y), metres).

    Args:
        key: Blackboard key the goal comes from; ``pick`` maps its value to the goal.
        turn_radps: Largest turn rate (the rate is twice the heading error, capped).
        tolerance_rad: SUCCESS within this of the goal heading.

    Blackboard variables:
        ``key`` [r], /sensors/odometry [r]
    """

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 turn_radps: float = 0.4, tolerance_rad: float = TURN_TOLERANCE_RAD) -> None:
        super().__init__(name, key, pick)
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
        key: Blackboard key the distance comes from; ``pick`` maps its value to it.
        speed_mps: Forward speed (negative: backwards).
        clear_m: Stop short (SUCCESS) when the laser ahead reads this or less; None: never
            (a robot backing up does not look behind).

    Blackboard variables:
        ``key`` [r], /sensors/odometry [r], /sensors/scan [r]
    """

    def __init__(self, name: str, key: str, pick: Callable[[Any], Any],
                 speed_mps: float = 0.2, clear_m: float | None = 0.375) -> None:
        super().__init__(name, key, pick)
        self.speed_mps, self.clear_m = speed_mps, clear_m
        self.start_xy: tuple[float, float] | None = None

    def initialise(self) -> None:
        """Take the distance; measure from here."""
        super().initialise()
        x, y, _ = self._odometry()
        self.start_xy = (x, y)

    def update(self) -> Status:
        """RUNNING while driving; SUCCESS after the distance or short of an obstacle."""
        assert self.start_xy is not None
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
