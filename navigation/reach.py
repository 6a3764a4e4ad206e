"""From where an object on a table can be reached: one stop per side of the table's outline.

For each side of the outline the stop faces the side at ``standoff_m`` from its edge, at the
foot of the perpendicular from the object, or slid along the side from there (kept
``end_margin_m`` inside the side's ends); the robot gets there by a pose ``approach_m`` out,
which the planner can reach, and a straight drive in. A side counts when that drive and the
stop keep the robot's base clear of anything the map holds but the table itself, and the stop
is within ``reach_m`` of the object (and ``plan_slack_m``, for a place seen from afar). None
counts: the object is out of reach. Plain geometry: the caller passes the outline and a test
of the map's occupied points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Occupied = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.bool_]]
"""Per point (x and y arrays, map frame, metres): True where the map, or the obstacles the
laser found, hold something."""


@dataclass(frozen=True)
class ReachConfig:
    """Settings of :func:`reach_poses` and of the in-reach test.

    Attributes:
        reach_m: The executive's own in-reach radius from the robot's centre to the object's
            (ground truth's is 0.5 m; the margin is the estimate's error).
        floor_reach_m: A fruit on the floor, placed by the laser (its centre taken a fruit's
            half width beyond the return, which a banana lying end on exceeds by up to 5
            cm), is in reach within this ...
        beyond_stop_m: ... unless it lies this much beyond the return the approach stopped
            at, from the lidar: then something nearer stopped it.
        facing_deg: In reach only within this of straight ahead.
        standoff_m: The robot's centre from the table's edge at the stop: the base, low
            enough to pass under the top, stops 3 cm short of the pedestal, which stands 3 cm
            inside the top's edge.
        approach_m: The pose the planner drives to, this far out from the edge: the first
            of these whose way in is clear (a narrow gap beside the table takes a nearer one).
        end_margin_m: The stop's foot is kept this far inside the ends of its side.
        slide_step_m: Where the way in to the object's own foot is not clear, the stop
            slides along the side this far at a time ...
        slide_steps: ... this many times to either side.
        approach_radius_m: The planner's goal is drawn within this of the approach pose.
        plan_slack_m: A side is planned for while its stop is within ``reach_m`` and this of
            the object: the place seen from afar is a few centimetres off, and the check at
            the stop, close up, decides.
        robot_radius_m: The base's radius.
        clear_m: The gap the base keeps to anything but the table on the way in (a
            narrower slot beside the table is not driven into: the laser's and the
            localiser's view there is of little but what is close).
        table_margin_m: Points within this of the outline are the table's own.
        stop_laser_m: The drive in stops short where the laser ahead reads this (the
            table's pedestal reads about 0.04 m at the stop).
    """

    @property
    def drive_in_limit_m(self) -> float:
        """The longest drive in there can be; a longer one is of a pose estimate gone wrong."""
        return max(self.approach_m) - self.standoff_m + self.approach_radius_m + 0.1

    reach_m: float = 0.46
    floor_reach_m: float = 0.52
    beyond_stop_m: float = 0.15
    facing_deg: float = 25.0
    standoff_m: float = 0.18
    approach_m: tuple[float, ...] = (0.55, 0.45, 0.35, 0.3)
    plan_slack_m: float = 0.08
    end_margin_m: float = 0.1
    slide_step_m: float = 0.05
    slide_steps: int = 6
    approach_radius_m: float = 0.15
    robot_radius_m: float = 0.18
    clear_m: float = 0.06
    table_margin_m: float = 0.05
    stop_laser_m: float = 0.03


@dataclass(frozen=True)
class ReachPose:
    """A side of the table to reach the object from.

    Attributes:
        side: ``west``, ``east``, ``south`` or ``north``.
        stop_xy: Where the robot's centre stops.
        approach_xy: The pose the planner drives to, out from the stop.
        heading_rad: The heading of the drive in (facing the table).
        distance_m: From the stop to the object.
    """

    side: str
    stop_xy: tuple[float, float]
    approach_xy: tuple[float, float]
    heading_rad: float
    distance_m: float

    @property
    def drive_in_m(self) -> float:
        """The straight drive from the approach pose to the stop."""
        return math.dist(self.stop_xy, self.approach_xy)

    def from_here(self, robot_xy: tuple[float, float], lateral_m: float = 0.1) -> ReachPose:
        """This side, driven in from where the robot stands if it stands on the side's line.

        On the line: within ``lateral_m`` of it, between the stop and the approach pose or a
        little beyond. The drive in then starts from the robot's foot on the line.
        """
        ux, uy = math.cos(self.heading_rad), math.sin(self.heading_rad)  # towards the table
        rx, ry = robot_xy[0] - self.stop_xy[0], robot_xy[1] - self.stop_xy[1]
        out = -(rx * ux + ry * uy)  # how far out from the stop
        side = abs(-rx * uy + ry * ux)
        if side > lateral_m or not 0.0 <= out <= self.drive_in_m + 0.2:
            return self
        foot = (self.stop_xy[0] - out * ux, self.stop_xy[1] - out * uy)
        return ReachPose(self.side, self.stop_xy, foot, self.heading_rad, self.distance_m)


def in_reach(robot: tuple[float, float, float], object_xy: tuple[float, float],
             config: ReachConfig) -> bool:
    """Whether the object is within ``reach_m`` of the robot's centre and nearly ahead."""
    x, y, yaw = robot
    dx, dy = object_xy[0] - x, object_xy[1] - y
    bearing = math.remainder(math.atan2(dy, dx) - yaw, math.tau)
    return math.hypot(dx, dy) <= config.reach_m and abs(bearing) <= math.radians(
        config.facing_deg)


def _sides(bounds: tuple[float, float, float, float]
           ) -> list[tuple[str, tuple[float, float], tuple[float, float], tuple[float, float]]]:
    """Each side's name, its two ends and its outward normal."""
    x0, y0, x1, y1 = bounds
    return [("west", (x0, y0), (x0, y1), (-1.0, 0.0)), ("east", (x1, y0), (x1, y1), (1.0, 0.0)),
            ("south", (x0, y0), (x1, y0), (0.0, -1.0)), ("north", (x0, y1), (x1, y1), (0.0, 1.0))]


def _feet(a: tuple[float, float], b: tuple[float, float], object_xy: tuple[float, float],
          config: ReachConfig) -> list[tuple[float, float]]:
    """Points of the side from ``a`` to ``b`` to stop at, nearest the object's foot first.

    The foot, then ``slide_step_m`` at a time to either side of it, kept ``end_margin_m``
    inside the ends.
    """
    length = math.dist(a, b)
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    along = (object_xy[0] - a[0]) * ux + (object_xy[1] - a[1]) * uy
    lo, hi = config.end_margin_m, length - config.end_margin_m
    if hi < lo:
        lo = hi = length / 2
    steps = [0.0] + [k * config.slide_step_m * sign for k in range(1, config.slide_steps + 1)
                     for sign in (1, -1)]
    shares = sorted({round(min(max(along + d, lo), hi), 6) for d in steps},
                    key=lambda t: abs(t - along))
    return [(a[0] + t * ux, a[1] + t * uy) for t in shares]


def _way_in_clear(start: tuple[float, float], end: tuple[float, float],
                  bounds: tuple[float, float, float, float], occupied: Occupied,
                  config: ReachConfig) -> bool:
    """Whether the base, driven from ``start`` to ``end``, touches nothing but the table."""
    x0, y0, x1, y1 = bounds
    m, r = config.table_margin_m, config.robot_radius_m + config.clear_m
    steps = max(2, math.ceil(math.dist(start, end) / 0.05) + 1)
    t = np.linspace(0.0, 1.0, steps)[:, None]
    angles = np.linspace(0.0, math.tau, 24, endpoint=False)
    ring = np.concatenate([[[0.0, 0.0]], *(rad * np.stack([np.cos(angles), np.sin(angles)], 1)
                                          for rad in (r / 2, r))])
    centres = np.asarray(start) + t * (np.asarray(end) - np.asarray(start))
    points = (centres[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    px, py = points[:, 0], points[:, 1]
    own = (px >= x0 - m) & (px <= x1 + m) & (py >= y0 - m) & (py <= y1 + m)
    return not bool(np.any(occupied(px[~own], py[~own])))


def reach_poses(object_xy: tuple[float, float], bounds: tuple[float, float, float, float],
                occupied: Occupied, config: ReachConfig | None = None) -> list[ReachPose]:
    """The sides the object can be reached from, nearest first (empty: out of reach).

    On each side, the stop nearest the object whose way in is clear (the stop slides along
    the side, away from a wall or a cupboard beside the table, while in reach).

    Args:
        object_xy: Where the object is on the table, map frame.
        bounds: The table's outline (x_min, y_min, x_max, y_max).
        occupied: The map's test of points.
        config: Settings.
    """
    config = config or ReachConfig()
    poses = []
    for side, a, b, (nx, ny) in _sides(bounds):
        pose = _side_pose(side, a, b, (nx, ny), object_xy, bounds, occupied, config)
        if pose is not None:
            poses.append(pose)
    return sorted(poses, key=lambda p: p.distance_m)


def _side_pose(side: str, a: tuple[float, float], b: tuple[float, float],
               normal: tuple[float, float], object_xy: tuple[float, float],
               bounds: tuple[float, float, float, float], occupied: Occupied,
               config: ReachConfig) -> ReachPose | None:
    """The side's nearest stop in reach with a clear way in, or None."""
    nx, ny = normal
    for fx, fy in _feet(a, b, object_xy, config):
        stop = (fx + nx * config.standoff_m, fy + ny * config.standoff_m)
        distance = math.dist(stop, object_xy)
        if distance > config.reach_m + config.plan_slack_m:
            continue
        for out_m in config.approach_m:
            out = (fx + nx * out_m, fy + ny * out_m)
            if _way_in_clear(out, stop, bounds, occupied, config):
                return ReachPose(side, stop, out, math.atan2(-ny, -nx), distance)
    return None


def nearest_side_m(object_xy: tuple[float, float], bounds: tuple[float, float, float, float],
                   config: ReachConfig | None = None) -> float:
    """How far the object is from the nearest side's stop, free or not (for the reason)."""
    config = config or ReachConfig()
    return min(math.dist((fx + nx * config.standoff_m, fy + ny * config.standoff_m), object_xy)
               for _, a, b, (nx, ny) in _sides(bounds)
               for fx, fy in _feet(a, b, object_xy, config)[:1])
