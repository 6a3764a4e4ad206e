"""The data-gathering branch: sensors to the blackboard, and the localiser, every tick.

After py_trees_ros' tutorials one and two: these are the only behaviours that write raw sensor
keys. The camera renders only on ticks where some behaviour asked for a frame (rendering is
the most expensive thing a tick does), by writing the zoom it wants to
``/sensors/camera_request``; the frame appears on the next tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from sim_world.interface import Robot

BLIND_SHARE = 0.5
"""The laser is blind when more than this share of its beams read no number (DESIGN.md)."""
MISSED_FRAMES = 5
"""The camera is blind when this many asked-for frames in a row did not come."""
LASER_BLIND = "laser blind"
CAMERA_BLIND = "camera gives no frames"


class _RobotBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour that takes the robot in ``setup(robot=...)``."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.robot: Robot | None = None
        self.bb = self.attach_blackboard_client(name=name)

    def setup(self, **kwargs: Any) -> None:
        """Take the robot handle.

        Raises:
            KeyError: If no ``robot`` is given.
        """
        if "robot" not in kwargs:
            raise KeyError(f"{self.name}: setup needs robot=<a Robot>")
        self.robot = kwargs["robot"]

    @property
    def _robot(self) -> Robot:
        if self.robot is None:
            raise RuntimeError(f"{self.name}: ticked before setup(robot=...)")
        return self.robot


class _DrivingBehaviour(_RobotBehaviour):
    """A behaviour that drives the robot: its odometry pose, and the wheels stopped at the end.

    It drives through :meth:`_drive`, which holds the wheels still while the laser is blind
    (a sensor fault, :class:`SensorHealth`).

    Blackboard variables:
        /sensors/odometry [r]
        /sensors/fault [r]
    """

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.bb.register_key(keys.ODOMETRY, access=Access.READ)
        self.bb.register_key(keys.FAULT, access=Access.READ)

    def _drive(self, linear_mps: float, angular_radps: float) -> None:
        """Command the wheels, or hold them still while the laser is blind."""
        fault = self.bb.get(keys.FAULT) if self.bb.exists(keys.FAULT) else None
        if fault is not None and fault.startswith(LASER_BLIND):
            linear_mps = angular_radps = 0.0
        self._robot.drive(linear_mps, angular_radps)

    def _odometry(self) -> tuple[float, float, float]:
        odo = self.bb.get(keys.ODOMETRY)
        return float(odo.x_m), float(odo.y_m), float(odo.yaw_rad)

    def terminate(self, new_status: Status) -> None:
        """Stop the wheels however it ended (preempted included)."""
        if self.robot is not None:
            self.robot.drive(0.0, 0.0)


class Camera2BB(_RobotBehaviour):
    """Renders a frame when one was requested; otherwise writes None.

    Blackboard variables:
        /sensors/camera_request [r][w]: zoom wanted (None: no frame); cleared once rendered.
        /sensors/camera [w]: the Frame rendered on this tick, or None.
    """

    def __init__(self, name: str = "Camera2BB") -> None:
        super().__init__(name)
        self.bb.register_key(keys.CAMERA_REQUEST, access=Access.WRITE)
        self.bb.register_key(keys.CAMERA, access=Access.WRITE)
        self.bb.set(keys.CAMERA_REQUEST, None)
        self.bb.set(keys.CAMERA, None)
        self.frames = 0
        self.missed = 0

    def update(self) -> Status:
        """Render if asked; always SUCCESS."""
        zoom = self.bb.get(keys.CAMERA_REQUEST)
        if zoom is None:
            self.bb.set(keys.CAMERA, None)
            self.feedback_message = "no frame wanted"
            return Status.SUCCESS
        frame = self._robot.camera(zoom=float(zoom))
        self.bb.set(keys.CAMERA, frame)
        if frame is None:  # lost: asked again on the next tick
            self.missed += 1
            self.feedback_message = f"no frame came ({self.missed} in a row)"
            return Status.SUCCESS
        self.bb.set(keys.CAMERA_REQUEST, None)
        self.frames += 1
        self.missed = 0
        self.feedback_message = f"frame {self.frames} at zoom {zoom:g}"
        return Status.SUCCESS


class Scan2BB(_RobotBehaviour):
    """Writes this tick's laser scan.

    Blackboard variables:
        /sensors/scan [w]: LaserScan.
    """

    def __init__(self, name: str = "Scan2BB") -> None:
        super().__init__(name)
        self.bb.register_key(keys.SCAN, access=Access.WRITE)
        self.bb.set(keys.SCAN, None)

    def update(self) -> Status:
        """Always SUCCESS."""
        scan = self._robot.scan()
        self.bb.set(keys.SCAN, scan)
        self.feedback_message = f"{len(scan.ranges_m)} beams, ahead {scan.ahead_m():.2f} m"
        return Status.SUCCESS


class Odometry2BB(_RobotBehaviour):
    """Writes this tick's wheel odometry and the simulated time.

    Blackboard variables:
        /sensors/odometry [w]: Odometry.
        /sensors/time_s [w]: simulated time in seconds.
    """

    def __init__(self, name: str = "Odometry2BB") -> None:
        super().__init__(name)
        self.bb.register_key(keys.ODOMETRY, access=Access.WRITE)
        self.bb.register_key(keys.TIME_S, access=Access.WRITE)
        self.bb.set(keys.ODOMETRY, None)
        self.bb.set(keys.TIME_S, 0.0)

    def update(self) -> Status:
        """Always SUCCESS."""
        self.bb.set(keys.ODOMETRY, self._robot.odometry())
        self.bb.set(keys.TIME_S, self._robot.time_s())
        return Status.SUCCESS


class SensorHealth(py_trees.behaviour.Behaviour):
    """Judges the sensors every tick: a blind laser, a camera that gives no frames.

    The laser is blind when more than :data:`BLIND_SHARE` of its beams read no number; the
    camera when :data:`MISSED_FRAMES` frames asked for in a row did not come. Driving
    behaviours hold the wheels while the laser is blind; ``SensorGuard`` ends the mission
    if a fault lasts.

    Args:
        camera: The Camera2BB whose missed frames are counted.

    Blackboard variables:
        /sensors/scan [r]
        /sensors/time_s [r]
        /sensors/fault [w]: ``laser blind: ...`` or ``camera gives no frames: ...``, or None.
        /sensors/fault_since_s [w]: when the present fault began, or None.
    """

    def __init__(self, camera: Camera2BB, name: str = "SensorHealth") -> None:
        super().__init__(name)
        self.camera = camera
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.SCAN, keys.TIME_S):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.FAULT, keys.FAULT_SINCE_S):
            self.bb.register_key(key, access=Access.WRITE)
            self.bb.set(key, None)

    def update(self) -> Status:
        """Always SUCCESS; the judgement is on the blackboard."""
        scan, now = self.bb.get(keys.SCAN), float(self.bb.get(keys.TIME_S))
        fault = None
        lost = scan.blind_share() if scan is not None else 0.0
        if lost > BLIND_SHARE:
            fault = f"{LASER_BLIND}: {lost:.0%} of its beams read nothing"
        elif self.camera.missed >= MISSED_FRAMES:
            fault = f"{CAMERA_BLIND}: {self.camera.missed} asked for in a row did not come"
        was = self.bb.get(keys.FAULT)
        self.bb.set(keys.FAULT, fault)
        if fault is None:
            self.bb.set(keys.FAULT_SINCE_S, None)
        elif was is None or was.split(":")[0] != fault.split(":")[0]:
            self.bb.set(keys.FAULT_SINCE_S, now)
        self.feedback_message = fault or "sensors well"
        return Status.SUCCESS


class Localise(py_trees.behaviour.Behaviour):
    """Feeds odometry and the scan to the localiser (a particle filter) every tick.

    Blackboard variables:
        /sensors/odometry [r], /sensors/scan [r]
        /services/localiser [r]: navigation.localiser.Localiser.
        /localisation/pose [w]: (3,) map-frame x, y, yaw.
        /localisation/covariance [w]: (3, 3).
    """

    def __init__(self, name: str = "Localise") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.ODOMETRY, keys.SCAN, keys.LOCALISER):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.POSE, access=Access.WRITE)
        self.bb.register_key(keys.COVARIANCE, access=Access.WRITE)
        self.bb.set(keys.POSE, np.zeros(3))
        self.bb.set(keys.COVARIANCE, np.eye(3))

    def update(self) -> Status:
        """SUCCESS once the sensors are in; FAILURE if they are missing."""
        odo, scan = self.bb.get(keys.ODOMETRY), self.bb.get(keys.SCAN)
        if odo is None or scan is None:
            self.feedback_message = "no odometry or scan yet"
            return Status.FAILURE
        localiser = self.bb.get(keys.LOCALISER)
        localiser.step((odo.x_m, odo.y_m, odo.yaw_rad), scan.ranges_m, scan.angles_rad,
                       odo.stamp_s)
        pose = np.array(localiser.pose, dtype=float)
        self.bb.set(keys.POSE, pose)
        self.bb.set(keys.COVARIANCE, np.array(localiser.covariance, dtype=float))
        self.feedback_message = f"({pose[0]:.2f}, {pose[1]:.2f}, {np.degrees(pose[2]):.0f} deg)"
        return Status.SUCCESS
