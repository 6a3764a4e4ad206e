"""Where a fruit is in the robot's own frame, for the arm: from the depth camera or the laser.

The robot's base frame (REP 103): x forward, y left, z up from the floor, origin at the
robot's centre. A depth image's value is the distance along the optical axis, so a pixel's
point is the camera's origin plus that distance times its ray scaled to unit forward length
(the pinhole model of :func:`perception.support.pixel_ray`, in the base frame).

From depth (:func:`locate_in_depth`): the box's pixels that stand above the surface the fruit
lies on and belong to the nearest thing in the box; the grasp point is over their centre
(the visible side's centroid moved half a radius away from the camera, where the centre of a
round fruit is) at the top of what was seen. From the laser (:func:`locate_by_laser`): the
nearest cluster of returns ahead, which cuts a floor fruit low; the grasp point is a fruit's
radius behind its centroid, where that cluster stands out from the beams beside it (a wall or
a table's side does not). Units: metres, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from perception.proposals import Box
from perception.support import CameraMount, Pinhole


@dataclass(frozen=True)
class GraspPoint:
    """Where the cup should meet a fruit, in the base frame.

    Attributes:
        x_m: Ahead of the robot's centre.
        y_m: To the left.
        top_m: Height of the fruit's top, or None where only its place is known (the laser).
        below_m: Height of what it lies on (the floor, or a table's top from the map).
        points: How many measurements it rests on.
    """

    x_m: float
    y_m: float
    top_m: float | None
    below_m: float
    points: int


@dataclass(frozen=True)
class LocateConfig:
    """Settings of the two estimates.

    Attributes:
        above_surface_m: A depth point this far above the surface belongs to the fruit.
        tallest_m: No fruit stands taller than this above its surface.
        depth_span_m: The fruit's points lie within this of the nearest ones, horizontally.
        min_points: Fewer points than this locate nothing.
        laser_half_width_rad: The laser looks for the fruit within this of ahead.
        laser_max_m: ... and nearer than this to the lidar.
        cluster_m: Returns within this of the nearest one are the same fruit.
        radius_m: A fruit's radius, from the laser's cut to its centre (by default).
        isolated_m: A fruit's returns stand out: the beams beside them reach this much
            further (a wall or a table's side goes on at about the same range).
        surface_bin_m: The height bins in which the surface round a fruit is looked for.
    """

    above_surface_m: float = 0.008
    tallest_m: float = 0.25
    depth_span_m: float = 0.15
    min_points: int = 12
    laser_half_width_rad: float = math.radians(30.0)
    laser_max_m: float = 0.6
    cluster_m: float = 0.1
    radius_m: float = 0.035
    isolated_m: float = 0.05
    surface_bin_m: float = 0.01


def depth_points(depth_m: NDArray[np.float32], box: Box, k: Pinhole, mount: CameraMount
                 ) -> NDArray[np.float64]:
    """(N, 3) base-frame points of a box's pixels with a finite, positive depth."""
    x0, y0 = max(0, int(box.x)), max(0, int(box.y))
    x1, y1 = min(depth_m.shape[1], x0 + int(box.w)), min(depth_m.shape[0], y0 + int(box.h))
    vs, us = np.mgrid[y0:y1, x0:x1]
    t = depth_m[y0:y1, x0:x1].astype(np.float64)
    keep = np.isfinite(t) & (t > 0)
    a = (us[keep] + 0.5 - k.cx_px) / k.fx_px  # right of the axis, per metre ahead
    b = (vs[keep] + 0.5 - k.cy_px) / k.fy_px  # below the axis, per metre ahead
    t = t[keep]
    p = mount.pitch_rad
    forward_x, forward_z = math.cos(p), -math.sin(p)
    down_x, down_z = -math.sin(p), -math.cos(p)
    x = mount.forward_m + t * (forward_x + b * down_x)
    y = -t * a
    z = mount.height_m + t * (forward_z + b * down_z)
    return np.stack([x, y, z], axis=1)


def surface_in_depth(depth_m: NDArray[np.float32], box: Box, k: Pinhole, mount: CameraMount,
                     config: LocateConfig | None = None) -> float | None:
    """The height of the flat surface round the fruit in ``box``: its commonest height.

    A fruit fills part of its box; the rest shows what it lies on, a floor or a table top,
    as many points at one height (a table's side, seen below its edge, spreads over all
    heights). None where the box has too few points.
    """
    c = config or LocateConfig()
    heights = depth_points(depth_m, box, k, mount)[:, 2]
    if len(heights) < c.min_points:
        return None
    bins = np.round(heights / c.surface_bin_m).astype(np.int64)
    values, counts = np.unique(bins, return_counts=True)
    mode = values[np.argmax(counts)]
    return float(np.median(heights[np.abs(bins - mode) <= 1]))


def locate_in_depth(depth_m: NDArray[np.float32], box: Box, k: Pinhole, mount: CameraMount,
                    below_m: float, config: LocateConfig | None = None) -> GraspPoint | None:
    """The grasp point of the fruit in ``box`` lying on a surface at height ``below_m``.

    None where too few of the box's pixels stand above that surface.
    """
    c = config or LocateConfig()
    pts = depth_points(depth_m, box, k, mount)
    height = pts[:, 2] - below_m
    pts = pts[(height > c.above_surface_m) & (height < c.tallest_m)]
    if len(pts) < c.min_points:
        return None
    reach = np.hypot(pts[:, 0] - mount.forward_m, pts[:, 1])
    pts = pts[reach <= np.percentile(reach, 10) + c.depth_span_m]
    if len(pts) < c.min_points:
        return None
    top = float(np.percentile(pts[:, 2], 95))
    x, y = float(np.median(pts[:, 0])), float(np.median(pts[:, 1]))
    # The visible side's centroid lies half a radius nearer the camera than the centre.
    away = math.atan2(y, x - mount.forward_m)
    elevation = math.atan2(mount.height_m - top, math.hypot(x - mount.forward_m, y))
    shift = 0.25 * (top - below_m) * math.cos(elevation)
    return GraspPoint(x + shift * math.cos(away), y + shift * math.sin(away), top, below_m,
                      len(pts))


def locate_by_laser(ranges_m: NDArray[np.float32], angles_rad: NDArray[np.float64],
                    mount: CameraMount, config: LocateConfig | None = None,
                    radius_m: float | None = None) -> GraspPoint | None:
    """The grasp point of the nearest thing the laser cuts ahead (a fruit on the floor).

    ``radius_m``: from the cut to the fruit's middle (default ``config.radius_m``). None
    where no return lies ahead within ``laser_max_m``.
    """
    c = config or LocateConfig()
    radius = c.radius_m if radius_m is None else radius_m
    ok = (np.isfinite(ranges_m) & (np.abs(angles_rad) <= c.laser_half_width_rad)
          & (ranges_m <= c.laser_max_m))
    if not ok.any():
        return None
    r, a = ranges_m[ok].astype(np.float64), angles_rad[ok]
    xs, ys = mount.lidar_forward_m + r * np.cos(a), r * np.sin(a)
    near = int(np.argmin(r))
    same = np.hypot(xs - xs[near], ys - ys[near]) <= c.cluster_m
    if not _isolated(ranges_m, np.flatnonzero(ok)[same], c.isolated_m):
        return None
    x, y = float(np.mean(xs[same])), float(np.mean(ys[same]))
    bearing = math.atan2(y, x - mount.lidar_forward_m)
    return GraspPoint(x + radius * math.cos(bearing), y + radius * math.sin(bearing), None, 0.0,
                      int(same.sum()))


def _isolated(ranges_m: NDArray[np.float32], beams: NDArray[np.int64], gap_m: float) -> bool:
    """The beams ``beams`` (indices, in order) have neighbours reaching ``gap_m`` further."""
    first, last = int(beams.min()), int(beams.max())
    for edge, beside in ((first, first - 1), (last, last + 1)):
        if (0 <= beside < len(ranges_m) and np.isfinite(ranges_m[beside])
                and ranges_m[beside] < ranges_m[edge] + gap_m):
            return False
    return True
