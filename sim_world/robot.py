"""The pybullet robot: implements :class:`sim_world.interface.Robot` over a URDF.

Conversions happen here, once: pybullet's RGBA buffer to (H, W, 3) uint8 RGB, ray-test
fractions to ranges, wheel joint angles to odometry. Joints and links are found by their
URDF names.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sim_world._pybullet import pybullet
from sim_world.arm import PybulletArm
from sim_world.config import RobotConfig
from sim_world.interface import ArmState, CameraIntrinsics, Frame, LaserScan, Odometry

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"
CAMERA_LINK = "camera_link"
LIDAR_LINK = "lidar_link"


def robot_urdf_path() -> Path:
    """The robot's URDF inside the package."""
    return Path(str(resources.files("sim_world") / "assets" / "robot.urdf"))


class PybulletRobot:
    """A differential-drive robot in a pybullet world.

    Not made directly: :class:`sim_world.world.World` builds it and calls
    :meth:`integrate_odometry` after each physics step batch.

    Args:
        client: The world's BulletClient.
        body: The robot's body id.
        config: Robot settings.
        rng: Noise source (lidar noise, encoder errors).
        clock: Callable returning the simulated time in seconds.
        render_kwargs: Callable returning extra getCameraImage arguments (lighting).
    """

    def __init__(
        self,
        client: Any,
        body: int,
        config: RobotConfig,
        rng: np.random.Generator,
        clock: Any,
        render_kwargs: Any,
    ) -> None:
        self._p = client
        self.body = body
        self.config = config
        self._rng = rng
        self._clock = clock
        self._render_kwargs = render_kwargs
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(self._p.getNumJoints(body)):
            info = self._p.getJointInfo(body, j)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        self._links = links
        try:
            self._left = joints[LEFT_WHEEL_JOINT]
            self._right = joints[RIGHT_WHEEL_JOINT]
            self._camera_link = links[CAMERA_LINK]
            self._lidar_link = links[LIDAR_LINK]
        except KeyError as e:
            raise ValueError(f"robot URDF lacks {e.args[0]!r}; needs joints {LEFT_WHEEL_JOINT}, "
                             f"{RIGHT_WHEEL_JOINT} and links {CAMERA_LINK}, {LIDAR_LINK}") from e
        self.arm = PybulletArm(client, body, joints, links, clock)
        odo = config.odometry
        # True wheel radii differ from the nominal one by a per-run systematic error.
        self._radius_scale = 1.0 + rng.normal(0.0, odo.radius_error_std, size=2)
        lidar = config.lidar
        self._angles = np.radians(
            lidar.angle_min_deg + lidar.increment_deg * np.arange(lidar.beam_count)
        )
        self._dirs_local = np.stack(
            [np.cos(self._angles), np.sin(self._angles), np.zeros_like(self._angles)], -1
        )
        self._odom = np.zeros(3)
        self._twist = (0.0, 0.0)
        self._last_wheels = self._wheel_angles()
        self._last_odom_t = clock()
        self._cmd = (0.0, 0.0)
        # Faults the world sets (sim_world.world.World, the scenario's [[faults]]).
        self.scan_loss = 0.0  # share of beams that read NaN
        self.frame_loss = 0.0  # share of frames that never come
        self.slip_factor = 1.0  # the base moves at this times the command; encoders report it
        self.drive(0.0, 0.0)

    # ------------------------------------------------------------------ Robot protocol

    def camera(self, zoom: float = 1.0) -> Frame | None:
        """Render the camera. ``zoom`` > 1 narrows the horizontal FOV by that factor.

        None when the frame is lost (a camera dropout).

        Raises:
            ValueError: If zoom is not in [1, 20].
        """
        if self.frame_loss > 0 and self._rng.random() < self.frame_loss:
            return None
        rgb, intrinsics, depth = self.render(zoom, segmentation=False, depth=True)
        return Frame(rgb=rgb, intrinsics=intrinsics, stamp_s=self._clock(), depth_m=depth)

    def scan(self) -> LaserScan:
        """Cast the lidar's rays and return ranges with Gaussian noise."""
        lidar = self.config.lidar
        pos, orn = self._link_pose(self._lidar_link)
        # A 2D lidar scans a level plane: the base's small pitch and roll on its casters
        # would otherwise tip far beams into the floor.
        yaw = self._p.getEulerFromQuaternion(orn)[2]
        c, s = math.cos(yaw), math.sin(yaw)
        dirs = self._dirs_local @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        origin = np.asarray(pos)
        starts = origin + dirs * lidar.range_min_m
        ends = origin + dirs * lidar.range_max_m
        hits = self._p.rayTestBatch(starts.tolist(), ends.tolist())
        fraction = np.array([h[2] for h in hits])
        hit = np.array([h[0] >= 0 for h in hits])
        ranges = lidar.range_min_m + fraction * (lidar.range_max_m - lidar.range_min_m)
        noise = self._rng.normal(0.0, lidar.noise_std_m, size=ranges.shape)
        ranges = np.clip(np.where(hit, ranges + noise, lidar.range_max_m), lidar.range_min_m,
                         lidar.range_max_m)
        if self.scan_loss > 0:
            ranges[self._rng.random(ranges.shape) < self.scan_loss] = np.nan
        return LaserScan(
            ranges_m=ranges.astype(np.float32),
            angle_min_rad=float(self._angles[0]),
            angle_max_rad=float(self._angles[-1]),
            angle_increment_rad=math.radians(lidar.increment_deg),
            range_min_m=lidar.range_min_m,
            range_max_m=lidar.range_max_m,
            stamp_s=self._clock(),
        )

    def odometry(self) -> Odometry:
        """Pose integrated from the wheel encoders since the start (odom frame)."""
        x, y, yaw = self._odom
        return Odometry(float(x), float(y), float(yaw), self._twist[0], self._twist[1],
                        self._clock())

    def drive(self, linear_mps: float, angular_radps: float) -> None:
        """Set the wheel motor velocities for a body twist (clipped to the limits)."""
        if not (math.isfinite(linear_mps) and math.isfinite(angular_radps)):
            raise ValueError(f"drive({linear_mps}, {angular_radps}): speeds must be finite")
        cfg = self.config
        v = float(np.clip(linear_mps, -cfg.max_linear_mps, cfg.max_linear_mps))
        w = float(np.clip(angular_radps, -cfg.max_angular_radps, cfg.max_angular_radps))
        self._cmd = (v, w)
        r, b = cfg.odometry.wheel_radius_m, cfg.odometry.track_width_m
        for joint, speed in ((self._left, (v - w * b / 2) / r), (self._right, (v + w * b / 2) / r)):
            self._p.setJointMotorControl2(
                self.body, joint, pybullet.VELOCITY_CONTROL,
                targetVelocity=speed * self.slip_factor,
                force=cfg.wheel_max_force_n,
            )

    def time_s(self) -> float:
        """Simulated time in seconds."""
        return float(self._clock())

    # ------------------------------------------------------------------ ArmedRobot protocol

    def arm_to(self, x_m: float, y_m: float, z_m: float) -> bool:
        """Move the cup's face to a base-frame point, pointing down; False if out of reach."""
        return self.arm.reach(x_m, y_m, z_m)

    def arm_stow(self) -> None:
        """Fold the arm back over the tray."""
        self.arm.stow()

    def suction(self, on: bool) -> None:
        """Suction on (it seals on a fruit the cup touches) or off (it lets go)."""
        self.arm.set_suction(on)

    def arm_state(self) -> ArmState:
        """The arm's encoders, contact switch and vacuum sensor."""
        return self.arm.state()

    # ------------------------------------------------------------------ world-side

    @property
    def command(self) -> tuple[float, float]:
        """The last (linear, angular) command after clipping."""
        return self._cmd

    def render(self, zoom: float = 1.0, segmentation: bool = False, depth: bool = False
               ) -> tuple[Any, ...]:
        """Render RGB, then depth in metres (``depth``), then segmentation (ground truth).

        The segmentation buffer is world-side only: it names the bodies.
        """
        if not 1.0 <= zoom <= 20.0:
            raise ValueError(f"camera zoom {zoom}: allowed 1..20")
        cam = self.config.camera
        hfov = math.degrees(2 * math.atan(math.tan(math.radians(cam.hfov_deg) / 2) / zoom))
        intrinsics = CameraIntrinsics(cam.width_px, cam.height_px, hfov)
        pos, orn = self._link_pose(self._camera_link)
        rot = np.asarray(self._p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        forward, up = rot[:, 0], rot[:, 2]
        view = self._p.computeViewMatrix(pos, (np.asarray(pos) + forward).tolist(), up.tolist())
        proj = self._p.computeProjectionMatrixFOV(
            intrinsics.vfov_deg, cam.width_px / cam.height_px, cam.near_m, cam.far_m
        )
        flags = 0 if segmentation else pybullet.ER_NO_SEGMENTATION_MASK
        _, _, rgba, zbuffer, seg = self._p.getCameraImage(
            cam.width_px, cam.height_px, view, proj, renderer=pybullet.ER_TINY_RENDERER,
            flags=flags, **self._render_kwargs(),
        )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(cam.height_px, cam.width_px, 4)
        out: list[Any] = [np.ascontiguousarray(rgba[..., :3]), intrinsics]
        if depth:
            # OpenGL's depth buffer to metres along the optical axis.
            z = np.asarray(zbuffer, dtype=np.float32).reshape(cam.height_px, cam.width_px)
            out.append(cam.far_m * cam.near_m / (cam.far_m - (cam.far_m - cam.near_m) * z))
        if segmentation:
            out.append(np.asarray(seg, dtype=np.int32).reshape(cam.height_px, cam.width_px))
        return tuple(out)

    def integrate_odometry(self) -> None:
        """Advance the encoder odometry from the wheel joint angles (called by the world)."""
        odo = self.config.odometry
        now = self._clock()
        wheels = self._wheel_angles()
        # Slipping, the wheels' true motion is slip_factor times what the encoders count.
        delta = (wheels - self._last_wheels) * self._radius_scale / self.slip_factor
        self._last_wheels = wheels
        noise_std = np.sqrt(odo.slip_noise_rad2_per_rad * np.abs(delta))
        delta = delta + self._rng.normal(0.0, 1.0, size=2) * noise_std
        ds_l, ds_r = delta * odo.wheel_radius_m
        ds = (ds_l + ds_r) / 2
        dyaw = (ds_r - ds_l) / odo.track_width_m
        x, y, yaw = self._odom
        mid = yaw + dyaw / 2
        self._odom = np.array(
            [x + ds * math.cos(mid), y + ds * math.sin(mid), _wrap(yaw + dyaw)]
        )
        dt = now - self._last_odom_t
        self._last_odom_t = now
        if dt > 0:
            self._twist = (float(ds / dt), float(dyaw / dt))

    def set_slip(self, factor: float) -> None:
        """Start or end a wheel slip (world-side): the base moves at ``factor`` x commanded."""
        self.slip_factor = factor
        self.drive(*self._cmd)

    def reset_odometry(self) -> None:
        """Zero the odometry frame at the current pose (the start of a run)."""
        self._odom = np.zeros(3)
        self._twist = (0.0, 0.0)
        self._last_wheels = self._wheel_angles()
        self._last_odom_t = self._clock()

    def _wheel_angles(self) -> np.ndarray:
        states = self._p.getJointStates(self.body, [self._left, self._right])
        return np.array([states[0][0], states[1][0]])

    def link_pose(self, link_name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """World pose of a link by URDF name (world-side, ground truth).

        Raises:
            KeyError: If the robot has no such link.
        """
        if link_name not in self._links:
            raise KeyError(f"robot has no link {link_name!r}; links: {', '.join(self._links)}")
        pos, orn = self._link_pose(self._links[link_name])
        return tuple(pos), tuple(orn)

    def _link_pose(self, link: int) -> tuple[Any, Any]:
        state = self._p.getLinkState(self.body, link, computeForwardKinematics=True)
        return state[4], state[5]


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi
