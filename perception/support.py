"""Whether a seen object stands on furniture, and where on it: the camera's rays and the map.

The lidar cuts the world a few centimetres above the floor, so for a fruit on a table it reads
the table's pedestal, not the fruit; the camera, on a mast above table height, sees the fruit
on the top. Two facts then say the fruit is on the table. The ray through the box's lowest row
meets the floor well beyond the laser's return: a thing standing on the floor where the laser
stopped would reach down nearer. And the ray through the box's centre meets the plane of a
table's top (raised by a fruit's half height) inside that table's outline, the outline the map
holds, with the laser's return at that table. Where it meets the plane is the object's place;
it is precise to a centimetre or two close up and coarse far off, where the ray grazes the
plane. Neither on the floor there nor on a table, the object stands beyond what the laser
stopped at (a fruit on the floor behind a table).
Plain numbers in and out: the caller gives the camera's mount, the pose and the map's tables.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from perception.geometry import PinholeIntrinsics
from perception.proposals import Box


@dataclass(frozen=True)
class CameraMount:
    """Where the camera sits on the robot (the robot's calibration, as in its URDF).

    Attributes:
        forward_m: Ahead of the robot's centre.
        height_m: Above the floor.
        pitch_rad: Tilt down from the horizontal.
        lidar_forward_m: Where the lidar sits ahead of the robot's centre.
    """

    forward_m: float = 0.13
    height_m: float = 0.9
    pitch_rad: float = 0.576
    lidar_forward_m: float = 0.17


class Pinhole(PinholeIntrinsics, Protocol):
    """A pinhole camera with its principal point's row too (a frame's intrinsics)."""

    @property
    def cy_px(self) -> float: ...  # noqa: D102


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera, in pixels, as plain numbers."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float


@dataclass(frozen=True)
class Support:
    """A piece of furniture fruit may stand on, as the map holds it.

    Attributes:
        name: Its name in the map.
        bounds: Outline (x_min, y_min, x_max, y_max), metres.
        height_m: Height of its top.
    """

    name: str
    bounds: tuple[float, float, float, float]
    height_m: float

    def gap_m(self, x: float, y: float) -> float:
        """Distance from a point to the outline (0 inside)."""
        x0, y0, x1, y1 = self.bounds
        return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


@dataclass(frozen=True)
class OnSupport:
    """An object found standing on a support: which one and where (map frame, metres)."""

    support: Support
    xy: tuple[float, float]


@dataclass(frozen=True)
class SupportTest:
    """Settings of :func:`locate_on_support`.

    Attributes:
        floor_excess_m: On the floor where the ray through the box's lowest row meets the
            floor no further than this beyond the laser's return.
        cut_px: A box whose lowest row is within this of the frame's lower edge is cut by it.
        centre_above_m: A fruit's half size: the box centre's ray meets the plane this far
            above a table's top, and a fruit on the floor is centred this far beyond the
            laser's return.
        on_margin_m: The meeting point may lie this far outside the outline (the pose's and
            the ray's error), and is then drawn inside it.
        laser_margin_m: The laser's return in the box's bearing lies within this of the
            support's outline (the pedestal stands a few centimetres inside the top).
        edge_margin_m: The ray through the box's lowest row meets the top within this of
            the outline.
    """

    floor_excess_m: float = 0.2
    cut_px: float = 2.0
    centre_above_m: float = 0.04
    on_margin_m: float = 0.25
    laser_margin_m: float = 0.15
    edge_margin_m: float = 0.05


def pixel_ray(u_px: float, v_px: float, k: Pinhole, mount: CameraMount,
              pose: tuple[float, float, float]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The map-frame ray (origin, unit direction) through a pixel of a frame taken at ``pose``."""
    x, y, yaw = pose
    c, s, p = math.cos(yaw), math.sin(yaw), mount.pitch_rad
    forward = np.array([math.cos(p) * c, math.cos(p) * s, -math.sin(p)])
    right = np.array([s, -c, 0.0])
    down = np.array([-math.sin(p) * c, -math.sin(p) * s, -math.cos(p)])
    d = forward + right * ((u_px - k.cx_px) / k.fx_px) + down * ((v_px - k.cy_px) / k.fy_px)
    origin = np.array([x + mount.forward_m * c, y + mount.forward_m * s, mount.height_m])
    return origin, d / np.linalg.norm(d)


def at_height(origin: NDArray[np.float64], direction: NDArray[np.float64], z_m: float
              ) -> tuple[float, float] | None:
    """Where the ray crosses the plane ``z = z_m`` ahead of its origin (None if it does not)."""
    if direction[2] >= -1e-6 or origin[2] <= z_m:
        return None
    t = (z_m - origin[2]) / direction[2]
    return float(origin[0] + t * direction[0]), float(origin[1] + t * direction[1])


class Place(enum.Enum):
    """Where a seen object stands, as far as the camera and the laser tell."""

    FLOOR = "on the floor, where the laser stopped"
    SUPPORT = "on a table"
    BEYOND = "beyond what the laser stopped at"


@dataclass(frozen=True)
class Placement:
    """A :class:`Place` and where.

    For ``SUPPORT`` the table and the object's point on it; for ``BEYOND`` where the ray
    through the box's lowest row meets the floor (None if it does not), the object's place if
    it stands on the floor there; for ``FLOOR`` the object's centre by the laser (its return
    in the box's bearing, a fruit's half width further), None without a laser range.
    """

    place: Place
    on: OnSupport | None = None
    floor_xy: tuple[float, float] | None = None


def lidar_xy(pose: tuple[float, float, float], mount: CameraMount) -> tuple[float, float]:
    """The map-frame position of the lidar on a robot at ``pose``."""
    x, y, yaw = pose
    return (x + mount.lidar_forward_m * math.cos(yaw), y + mount.lidar_forward_m * math.sin(yaw))


def _laser_point(pose: tuple[float, float, float], range_m: float, bearing_rad: float,
                 mount: CameraMount) -> tuple[float, float]:
    """The map-frame point of a laser return."""
    lx, ly = lidar_xy(pose, mount)
    return (lx + range_m * math.cos(pose[2] + bearing_rad),
            ly + range_m * math.sin(pose[2] + bearing_rad))


def place_object(box: Box, k: Pinhole, mount: CameraMount, pose: tuple[float, float, float],
                 laser_range_m: float | None, supports: Sequence[Support],
                 frame_height_px: int, test: SupportTest | None = None) -> Placement:
    """Where a box's object stands: on the floor where the laser stopped, on a table, beyond.

    On the floor: the ray through the box's lowest row meets the floor within
    ``floor_excess_m`` beyond the laser's return (a fruit's near side stops the laser, its
    silhouette's lowest point is under its centre), or the box is cut by the frame's lower
    edge (its lowest row is not seen), or there is no laser range. Otherwise on the nearest
    table whose top the centre's ray meets inside (or within ``on_margin_m`` of) its outline,
    with the lowest row's ray meeting the top within ``edge_margin_m`` of the outline (a
    fruit on the floor behind a table shows above the top's far edge) and the laser's return
    at the table; else beyond.

    Args:
        box: The object's box in a frame taken at ``pose`` (zoom-1 or not: ``k`` says).
        k: That frame's camera.
        mount: The camera's and the lidar's mounting.
        pose: The robot's map-frame (x, y, yaw) for that frame.
        laser_range_m: The lidar's nearest return within the box's bearings (None: unknown).
        supports: The map's tables.
        frame_height_px: The frame's height.
        test: Settings.
    """
    test = test or SupportTest()
    u, bottom = box.x + 0.5 * box.w, float(box.y + box.h)
    bearing = math.atan2(k.cx_px - u, k.fx_px)
    if laser_range_m is None or not math.isfinite(laser_range_m):
        return Placement(Place.FLOOR)
    centre_xy = _laser_point(pose, laser_range_m + test.centre_above_m, bearing, mount)
    if bottom >= frame_height_px - test.cut_px:
        return Placement(Place.FLOOR, floor_xy=centre_xy)
    origin, low = pixel_ray(u, bottom, k, mount, pose)
    floor = at_height(origin, low, 0.0)
    hit = _laser_point(pose, laser_range_m, bearing, mount)
    eye = (float(origin[0]), float(origin[1]))
    if floor is not None and math.dist(floor, eye) - math.dist(hit, eye) <= test.floor_excess_m:
        return Placement(Place.FLOOR, floor_xy=centre_xy)
    _, centre = pixel_ray(u, box.y + 0.5 * box.h, k, mount, pose)
    found: list[tuple[float, OnSupport]] = []
    for s in supports:
        xy = at_height(origin, centre, s.height_m + test.centre_above_m)
        foot = at_height(origin, low, s.height_m)
        if (xy is None or s.gap_m(*xy) > test.on_margin_m or foot is None
                or s.gap_m(*foot) > test.edge_margin_m or s.gap_m(*hit) > test.laser_margin_m):
            continue
        x0, y0, x1, y1 = s.bounds
        inside = (min(max(xy[0], x0), x1), min(max(xy[1], y0), y1))
        found.append((math.dist(inside, eye), OnSupport(s, inside)))
    if not found:
        return Placement(Place.BEYOND, floor_xy=floor)
    return Placement(Place.SUPPORT, min(found, key=lambda f: f[0])[1])
