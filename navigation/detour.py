"""A way round what stops a straight approach: back off, out to the clearer side, past, face.

The detour is planned once, on the odometry (smooth over a few metres, where a localiser's
estimate may jump), as legs for the robot's motion primitives: back ``back_m`` (a stalled
robot), turn ``turn_rad`` off the heading towards the side the laser shows clearer, drive
``out_m``, turn back to the old heading, drive past the obstacle, and face the nearest place
the object can be on the old line. Radians and metres.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class Side(enum.Enum):
    """Which way a detour goes."""

    LEFT = 1.0
    RIGHT = -1.0


@dataclass(frozen=True)
class DetourConfig:
    """Settings.

    Attributes:
        turn_deg: How far the detour turns off the heading.
        out_m: How far it drives out.
        pass_m: How far beyond the obstacle it drives along before facing the object.
        clear_m: A drive out or along stops short when the laser ahead reads this.
        margin_m: The object lies at least this beyond the obstacle.
        sector_deg: The sides are compared on beams from this far off ahead to 90 degrees.
    """

    turn_deg: float = 60.0
    out_m: float = 0.45
    pass_m: float = 0.3
    clear_m: float = 0.375
    margin_m: float = 0.15
    sector_deg: float = 20.0


@dataclass(frozen=True)
class DetourPlan:
    """The legs of one detour, in the odometry frame.

    Attributes:
        side: Which way it goes.
        back_m: Reverse this far first (0: not at all).
        out_heading_rad: The heading of the drive out.
        out_m: The drive out's length.
        heading_rad: The old heading, driven along past the obstacle.
        past_m: The drive past's length.
        face_xy_m: The object's nearest possible place on the old line, faced at the end.
    """

    side: Side
    back_m: float
    out_heading_rad: float
    out_m: float
    heading_rad: float
    past_m: float
    face_xy_m: tuple[float, float]


def clearer_side(angles_rad: NDArray[np.float64], ranges_m: NDArray[np.float32],
                 range_max_m: float, sector_deg: float = 20.0) -> Side:
    """The side whose nearest return, ``sector_deg`` to 90 degrees off ahead, is further.

    Left when both are equal.
    """
    nearest = {}
    for side in Side:
        off = angles_rad * side.value
        sector = (off >= math.radians(sector_deg)) & (off <= math.pi / 2) & np.isfinite(ranges_m)
        nearest[side] = float(np.min(ranges_m[sector], initial=range_max_m))
    return Side.LEFT if nearest[Side.LEFT] >= nearest[Side.RIGHT] else Side.RIGHT


def plan_detour(pose: tuple[float, float, float], side: Side, ahead_m: float,
                beyond_m: float, config: DetourConfig, back_m: float = 0.0) -> DetourPlan:
    """The detour from an odometry pose past an obstacle ``ahead_m`` ahead.

    Args:
        pose: Odometry x, y, yaw where the robot stopped.
        side: Which way to go round (:func:`clearer_side`).
        ahead_m: The obstacle's range ahead (0 for a stall: what holds the robot is at its
            base).
        beyond_m: How far the object is, at least.
        config: Settings.
        back_m: How far to reverse first.
    """
    x, y, yaw = pose
    reach = max(beyond_m, ahead_m + config.margin_m)
    return DetourPlan(side, back_m, yaw + side.value * math.radians(config.turn_deg),
                      config.out_m, yaw, ahead_m + config.pass_m,
                      (x + reach * math.cos(yaw), y + reach * math.sin(yaw)))
