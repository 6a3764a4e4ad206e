"""Frozen, checked configuration of the simulated robot and world (units in the names)."""

from __future__ import annotations

from dataclasses import dataclass, field


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class CameraConfig:
    """The RGB camera (TinyRenderer).

    Attributes:
        width_px: Image width.
        height_px: Image height.
        hfov_deg: Horizontal field of view (the paper's robot: 80 degrees).
        near_m: Near clipping plane.
        far_m: Far clipping plane.
    """

    width_px: int = 320
    height_px: int = 240
    hfov_deg: float = 80.0
    near_m: float = 0.03
    far_m: float = 20.0

    def __post_init__(self) -> None:
        _check(16 <= self.width_px <= 4096 and 16 <= self.height_px <= 4096,
               f"camera size {self.width_px}x{self.height_px} px: allowed 16..4096 per side")
        _check(1.0 <= self.hfov_deg <= 170.0, f"camera hfov_deg {self.hfov_deg}: allowed 1..170")
        _check(0 < self.near_m < self.far_m, "camera needs 0 < near_m < far_m")


@dataclass(frozen=True)
class LidarConfig:
    """The planar lidar.

    Attributes:
        angle_min_deg: First beam, degrees (negative is to the right).
        angle_max_deg: Last beam, degrees.
        increment_deg: Angle between beams.
        range_min_m: Shortest reading.
        range_max_m: Longest reading; a beam that hits nothing reads this.
        noise_std_m: Standard deviation of the Gaussian range noise.
    """

    angle_min_deg: float = -90.0
    angle_max_deg: float = 90.0
    increment_deg: float = 1.0
    range_min_m: float = 0.02
    range_max_m: float = 30.0
    noise_std_m: float = 0.01

    def __post_init__(self) -> None:
        _check(self.angle_min_deg < self.angle_max_deg, "lidar needs angle_min_deg < angle_max_deg")
        _check(self.increment_deg > 0, f"lidar increment_deg {self.increment_deg}: must be > 0")
        _check(0 <= self.range_min_m < self.range_max_m,
               "lidar needs 0 <= range_min_m < range_max_m")
        _check(self.noise_std_m >= 0, "lidar noise_std_m must be >= 0")

    @property
    def beam_count(self) -> int:
        """Number of beams, both ends included."""
        return round((self.angle_max_deg - self.angle_min_deg) / self.increment_deg) + 1


@dataclass(frozen=True)
class OdometryConfig:
    """Wheel-encoder odometry and how it drifts.

    Attributes:
        wheel_radius_m: Nominal wheel radius used for integration.
        track_width_m: Nominal distance between the wheels.
        radius_error_std: Per-run systematic error of each wheel's true-vs-nominal radius
            (a fraction; 0.001 is 0.1%).
        slip_noise_rad2_per_rad: Random encoder noise: variance of each wheel increment
            grows by this much per radian turned.
    """

    # Calibrated, not the URDF's 0.04 m: Bullet's collision margin makes the wheels roll on
    # a slightly larger radius.
    wheel_radius_m: float = 0.04116
    track_width_m: float = 0.32
    radius_error_std: float = 0.001
    slip_noise_rad2_per_rad: float = 0.00005

    def __post_init__(self) -> None:
        _check(self.wheel_radius_m > 0 and self.track_width_m > 0,
               "odometry needs positive wheel_radius_m and track_width_m")
        _check(self.radius_error_std >= 0 and self.slip_noise_rad2_per_rad >= 0,
               "odometry noise parameters must be >= 0")


@dataclass(frozen=True)
class RobotConfig:
    """The whole robot.

    Attributes:
        camera: Camera settings.
        lidar: Lidar settings.
        odometry: Odometry settings.
        max_linear_mps: Commands are clipped to this forward speed.
        max_angular_radps: Commands are clipped to this turn rate.
        wheel_max_force_n: Torque limit of the wheel motors (pybullet's motor "force").
    """

    camera: CameraConfig = field(default_factory=CameraConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    max_linear_mps: float = 0.8
    max_angular_radps: float = 2.5
    wheel_max_force_n: float = 3.0

    def __post_init__(self) -> None:
        _check(self.max_linear_mps > 0 and self.max_angular_radps > 0,
               "robot speed limits must be > 0")


@dataclass(frozen=True)
class WorldConfig:
    """The simulation.

    Attributes:
        physics_hz: Physics rate.
        gui: Open the pybullet GUI instead of running headless (DIRECT).
        robot: Robot settings.
        shadows: Let TinyRenderer cast shadows (slower).
    """

    physics_hz: int = 240
    gui: bool = False
    robot: RobotConfig = field(default_factory=RobotConfig)
    shadows: bool = False

    def __post_init__(self) -> None:
        _check(30 <= self.physics_hz <= 2000, f"physics_hz {self.physics_hz}: allowed 30..2000")
