"""The robot interface: the only door between the executive and a world.

Everything the executive may know about the robot's surroundings comes through a
:class:`Robot`: camera frames, laser scans, wheel odometry and the clock. Ground truth
(the true pose, which object is which) is deliberately absent; it lives on the world
object and is used for scoring and pictures only.

Frames follow REP 103: x forward, y left, z up, angles counter-clockwise in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a rendered frame.

    Attributes:
        width_px: Image width in pixels.
        height_px: Image height in pixels.
        hfov_deg: Horizontal field of view in degrees.
    """

    width_px: int
    height_px: int
    hfov_deg: float

    @property
    def fx_px(self) -> float:
        """Focal length in pixels (square pixels, so fy equals fx)."""
        return (self.width_px / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy_px(self) -> float:
        """Vertical focal length in pixels."""
        return self.fx_px

    @property
    def cx_px(self) -> float:
        """Principal point, x."""
        return self.width_px / 2.0

    @property
    def cy_px(self) -> float:
        """Principal point, y."""
        return self.height_px / 2.0

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view in degrees, from the horizontal one and the aspect."""
        return math.degrees(2.0 * math.atan((self.height_px / 2.0) / self.fx_px))

    def bearing_rad(self, u_px: float) -> float:
        """Bearing of an image column, positive to the left (REP 103)."""
        return math.atan2(self.cx_px - u_px, self.fx_px)


@dataclass(frozen=True)
class Frame:
    """One camera image.

    Attributes:
        rgb: (H, W, 3) uint8 RGB image.
        intrinsics: The intrinsics it was rendered with (zoom narrows the FOV).
        stamp_s: Simulated time of the render in seconds.
        depth_m: The RGB-D camera's depth image, or None.
    """

    rgb: NDArray[np.uint8]
    intrinsics: CameraIntrinsics
    stamp_s: float
    depth_m: NDArray[np.float32] | None = None
    """(H, W) float32 depth along the optical axis in metres, where the camera gives one."""


@dataclass(frozen=True)
class LaserScan:
    """One planar laser scan, in the style of sensor_msgs/LaserScan.

    Beam ``i`` points at ``angle_min_rad + i * angle_increment_rad`` in the lidar frame.
    A beam that hits nothing reads ``range_max_m``.

    Attributes:
        ranges_m: (N,) float32 ranges in metres.
        angle_min_rad: Angle of the first beam.
        angle_max_rad: Angle of the last beam.
        angle_increment_rad: Angle between beams.
        range_min_m: Shortest valid range.
        range_max_m: Longest range; also the value of a beam that hits nothing.
        stamp_s: Simulated time of the scan in seconds.
    """

    ranges_m: NDArray[np.float32]
    angle_min_rad: float
    angle_max_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    stamp_s: float

    @property
    def angles_rad(self) -> NDArray[np.float64]:
        """(N,) beam angles in radians."""
        index = np.arange(len(self.ranges_m), dtype=np.float64)
        return np.asarray(self.angle_min_rad + self.angle_increment_rad * index, dtype=np.float64)

    def ahead_m(self, half_width_rad: float = math.radians(5.0)) -> float:
        """Shortest range within ``half_width_rad`` of straight ahead (range_max if none).

        Beams that read no number (a faulty laser) are left out; NaN when every beam there
        is one, so that no "near enough" or "clear" test passes on it.
        """
        near = np.abs(self.angles_rad) <= half_width_rad
        if not near.any():
            return self.range_max_m
        read = self.ranges_m[near]
        read = read[np.isfinite(read)]
        return float(np.min(read)) if read.size else math.nan

    def blind_share(self) -> float:
        """The share of beams that read no number (NaN or infinite)."""
        return float(np.mean(~np.isfinite(self.ranges_m))) if self.ranges_m.size else 1.0


@dataclass(frozen=True)
class Odometry:
    """Pose integrated from the wheel encoders (it drifts) and the current twist.

    Attributes:
        x_m: Position in the odometry frame, x.
        y_m: Position in the odometry frame, y.
        yaw_rad: Heading in the odometry frame.
        linear_mps: Forward speed from the encoders.
        angular_radps: Turn rate from the encoders.
        stamp_s: Simulated time in seconds.
    """

    x_m: float
    y_m: float
    yaw_rad: float
    linear_mps: float
    angular_radps: float
    stamp_s: float


@runtime_checkable
class Robot(Protocol):
    """What a behaviour may ask of a robot. The pybullet robot and test fakes implement it."""

    def camera(self, zoom: float = 1.0) -> Frame | None:
        """Render the camera; ``zoom`` > 1 narrows the field of view by that factor.

        None when no frame came (a camera fault).
        """
        ...

    def scan(self) -> LaserScan:
        """Read the lidar."""
        ...

    def odometry(self) -> Odometry:
        """Read the wheel odometry."""
        ...

    def drive(self, linear_mps: float, angular_radps: float) -> None:
        """Command the differential drive; the command holds until the next one."""
        ...

    def time_s(self) -> float:
        """Simulated time in seconds."""
        ...


@dataclass(frozen=True)
class ArmState:
    """What the arm's own sensors say.

    Attributes:
        tip_m: The suction cup's face in the base frame (x forward, y left, z up from the
            floor), by forward kinematics of the joint encoders.
        moving: Some joint still moves.
        touching: The cup's contact switch is pressed.
        holding: The cup's vacuum sensor reads a seal: something is held.
        stamp_s: Simulated time in seconds.
    """

    tip_m: tuple[float, float, float]
    moving: bool
    touching: bool
    holding: bool
    stamp_s: float


@runtime_checkable
class ArmedRobot(Robot, Protocol):
    """A robot with an arm whose suction cup holds what it touches while the suction is on."""

    def arm_to(self, x_m: float, y_m: float, z_m: float) -> bool:
        """Move the cup's face to a base-frame point, the cup pointing down.

        False, and nothing moves, where the point is outside the arm's reach.
        """
        ...

    def arm_stow(self) -> None:
        """Fold the arm back over the tray (where it carries what it holds)."""
        ...

    def suction(self, on: bool) -> None:
        """Switch the suction on (it seals on what the cup touches) or off (it lets go)."""
        ...

    def arm_state(self) -> ArmState:
        """Read the arm's sensors."""
        ...
