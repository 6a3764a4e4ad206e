"""How big a box is in the world: the camera's pinhole model with the laser's range.

A box's pixels alone say nothing about size: a fruit near by and a patch of wooden floor seen
through a doorway can fill the same box and carry the same colours. The lidar, mounted low
and looking the same way as the camera, reads how far the nearest thing in the box's
bearings is; with the pinhole model that gives the box's width and height in metres. A fruit
is a hand-sized thing, so a box several decimetres wide is not one, whatever its pixels
score. Plain numbers in and out: the caller passes the camera's focal length and principal
point and the scan's beams.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from perception.proposals import Box


@dataclass(frozen=True)
class Extent:
    """A box's size in the world, as far as the laser tells.

    Attributes:
        range_m: Shortest laser range within the box's bearings (the nearest thing there).
        width_m: The box's width at that range.
        height_m: The box's height at that range.
    """

    range_m: float
    width_m: float
    height_m: float


@dataclass(frozen=True)
class SizePrior:
    """The sizes a sought object can have.

    Attributes:
        min_m: Smallest plausible largest side (a fruit is not a speck).
        max_m: Largest plausible largest side. The fruit of the house are 6 to 22 cm; the
            box adds its dilation and a table's pedestal sits a few centimetres behind a
            fruit on the table top, so the bound leaves room.
        max_range_m: A box whose nearest laser return is farther than this is not checked
            against ``max_m`` but refused outright: the search looks in one room.
    """

    min_m: float = 0.03
    max_m: float = 0.32
    max_range_m: float = 8.0

    def __post_init__(self) -> None:
        if not 0.0 < self.min_m < self.max_m:
            raise ValueError(f"SizePrior needs 0 < min_m < max_m, got {self.min_m}, "
                             f"{self.max_m}")

    def admits(self, extent: Extent | None) -> bool:
        """Whether an object of this extent can be the sought one (True if unknown)."""
        if extent is None:
            return True
        if extent.range_m > self.max_range_m:
            return False
        side = max(extent.width_m, extent.height_m)
        return self.min_m <= side <= self.max_m


def _bearings(box: Box, fx_px: float, cx_px: float, angles_rad: NDArray[np.float64]
              ) -> tuple[float, float, NDArray[np.bool_]]:
    """A box's left and right bearings and the beams within them (half a spacing wider)."""
    left = math.atan2(cx_px - box.x, fx_px)
    right = math.atan2(cx_px - (box.x + box.w), fx_px)
    step = float(np.min(np.abs(np.diff(angles_rad)))) if len(angles_rad) > 1 else 0.0
    inside = (angles_rad >= right - step / 2) & (angles_rad <= left + step / 2)
    return left, right, inside


def box_extent(box: Box, fx_px: float, fy_px: float, cx_px: float,
               angles_rad: NDArray[np.float64], ranges_m: NDArray[np.float32]
               ) -> Extent | None:
    """The box's size at the range of the nearest laser return within its bearings.

    Args:
        box: A box in a frame.
        fx_px: Horizontal focal length of that frame in pixels (narrower when zoomed).
        fy_px: Vertical focal length in pixels.
        cx_px: Principal point column.
        angles_rad: (N,) laser beam angles, positive to the left, in the camera's heading.
        ranges_m: (N,) ranges of those beams.

    Returns:
        The extent, or None when no beam falls within the box's bearings (a box outside
        the laser's field).
    """
    left, right, inside = _bearings(box, fx_px, cx_px, angles_rad)
    if not inside.any():
        return None
    reach = float(np.min(ranges_m[inside]))
    bearing = 0.5 * (left + right)
    depth = reach * math.cos(bearing)  # distance along the optical axis
    return Extent(reach, box.w * depth / fx_px, box.h * depth / fy_px)


def range_through(box: Box, fx_px: float, cx_px: float, angles_rad: NDArray[np.float64],
                  ranges_m: NDArray[np.float32], share: float = 0.5) -> float | None:
    """How far what the middle of a box shows is: the median range of the beams through it.

    Unlike :func:`box_extent`'s nearest return, a beam grazing an obstacle at the box's
    side does not decide: the beams through the middle ``share`` of the box's bearings do
    (the one nearest its centre when none falls there). None when no beam is within the
    box's bearings.
    """
    left, right, inside = _bearings(box, fx_px, cx_px, angles_rad)
    if not inside.any():
        return None
    centre, half = 0.5 * (left + right), 0.5 * share * (left - right)
    middle = np.abs(angles_rad - centre) <= half
    if not middle.any():
        middle = np.abs(angles_rad - centre) == np.min(np.abs(angles_rad - centre))
    return float(np.median(ranges_m[middle]))


def box_bearing(box: Box, fx_px: float, cx_px: float) -> float:
    """Bearing of a box's centre from the camera's axis (radians, positive to the left)."""
    return math.atan2(cx_px - (box.x + 0.5 * box.w), fx_px)


def box_position(box: Box, fx_px: float, cx_px: float, range_m: float,
                 pose: tuple[float, float, float]) -> tuple[float, float]:
    """Map-frame point of what a box shows: its centre's bearing at ``range_m`` from ``pose``.

    Args:
        box: A box in a frame.
        fx_px: Horizontal focal length of that frame in pixels.
        cx_px: Principal point column.
        range_m: How far the box's object is (an :class:`Extent`'s ``range_m``).
        pose: The robot's map-frame (x, y, yaw) when the frame was taken.
    """
    bearing = box_bearing(box, fx_px, cx_px)
    x, y, yaw = pose
    return (x + range_m * math.cos(yaw + bearing), y + range_m * math.sin(yaw + bearing))


class PinholeIntrinsics(Protocol):
    """A camera's focal lengths and principal point in pixels (a frame's intrinsics)."""

    @property
    def fx_px(self) -> float: ...  # noqa: D102

    @property
    def fy_px(self) -> float: ...  # noqa: D102

    @property
    def cx_px(self) -> float: ...  # noqa: D102


class PlanarScan(Protocol):
    """A 2D laser scan: beam angles from straight ahead and their ranges."""

    @property
    def angles_rad(self) -> NDArray[np.float64]: ...  # noqa: D102

    @property
    def ranges_m(self) -> NDArray[np.float32]: ...  # noqa: D102


def extents_in(intrinsics: PinholeIntrinsics, scan: PlanarScan | None
               ) -> Callable[[Box], Extent | None] | None:
    """A box's size in the world for boxes of one frame, from the scan of the same tick.

    The lidar and the camera look the same way from the robot's centre line, so a beam's
    angle is a bearing in the camera's view; the frame's own intrinsics carry its zoom.
    None without a scan.
    """
    if scan is None:
        return None
    k = intrinsics
    angles, ranges = scan.angles_rad, scan.ranges_m

    def extent(box: Box) -> Extent | None:
        return box_extent(box, k.fx_px, k.fy_px, k.cx_px, angles, ranges)

    return extent


@dataclass(frozen=True)
class BlockedTest:
    """Settings of :func:`object_beyond_stop`.

    Attributes:
        smallest_m: The smallest object's largest side: a box of ``s`` pixels is of an
            object at least ``smallest_m * fx / s`` away.
        blocked_margin_m: The stop is at an obstacle when the object's size in pixels puts
            it at least this much further than the laser's range ahead.
        laser_margin_m: The stop is at an obstacle when the laser through the middle of the
            object's box reads at least this much further than straight ahead (the beams are
            precise to a centimetre; a fruit's front and its sides differ by a few).
        size: What an object can measure.
    """

    smallest_m: float = 0.06
    blocked_margin_m: float = 0.5
    laser_margin_m: float = 0.15
    size: SizePrior = field(default_factory=SizePrior)


def object_beyond_stop(tracked: Box, matched: Box | None, frame_wh_px: tuple[int, int],
                       intrinsics: PinholeIntrinsics, scan: PlanarScan, ahead_m: float,
                       test: BlockedTest) -> float | None:
    """How far the object is when what the laser stopped at cannot be it; else None.

    Two tests, either enough. By size in pixels: ``matched`` (the frame's match inside the
    tracked box, measured without the laser, which would measure it at the obstacle's range)
    is so small that even the smallest object of that size lies ``blocked_margin_m`` beyond
    the stop; not for a box at the frame's edge, which is cut, not small. By the laser
    through the middle of the box: it reads ``laser_margin_m`` beyond the beams straight
    ahead, and the box is of an object's size at that range (an obstacle beside the line of
    approach stops the beams ahead while those through the object pass it).

    Args:
        tracked: The tracker's box (widened to its smallest side).
        matched: The match nearest it in this frame, or None.
        frame_wh_px: The frame's width and height.
        intrinsics: The frame's camera.
        scan: The scan of the same tick.
        ahead_m: The laser's range straight ahead, where the robot stopped.
        test: The margins.

    Returns:
        The larger estimate of the object's range among the tests that pass, or None.
    """
    w, h = frame_wh_px
    k = intrinsics
    if matched is not None:
        x, y = matched.centre
        inside = tracked.x <= x <= tracked.x + tracked.w and tracked.y <= y <= tracked.y + tracked.h
        matched = matched if inside else None
    at_edge = not tracked.within(w, h, margin_px=2)
    estimates = []
    if matched is not None and not at_edge:
        least = test.smallest_m * k.fx_px / max(matched.w, matched.h)
        if least - ahead_m >= test.blocked_margin_m:
            estimates.append(least)
    sized = matched or tracked
    through = range_through(sized, k.fx_px, k.cx_px, scan.angles_rad, scan.ranges_m)
    if through is not None and through - ahead_m >= test.laser_margin_m:
        extent = Extent(through, sized.w * through / k.fx_px, sized.h * through / k.fy_px)
        # A box cut by the frame's edge is smaller than its object, not larger.
        if test.size.admits(extent) or (
                at_edge and max(extent.width_m, extent.height_m) <= test.size.max_m):
            estimates.append(through)
    return max(estimates, default=None)
