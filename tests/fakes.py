"""A fake robot implementing the robot interface, for behaviour tests without a simulator."""

from __future__ import annotations

import math

import numpy as np

from sim_world.interface import CameraIntrinsics, Frame, LaserScan, Odometry


class FakeRobot:
    """Integrates commanded twists exactly; frames and the range ahead are scripted.

    The laser reads 5 m everywhere (walls), or the walls of a rectangular ``room``, the
    scripted range straight ahead, and the round objects it is given, at their true range
    and bearing.

    Args:
        frames: A function (yaw_rad, zoom) -> (H, W, 3) image, or None for blank frames.
        ahead_m: A function (x_m) -> range straight ahead, or None for 5 m.
        objects: (x_m, y_m, radius_m) of round things the laser sees.
        room: (x_min, y_min, x_max, y_max) of walls round the robot, or None.
    """

    def __init__(self, frames=None, ahead_m=None, dt_s: float = 0.1,
                 objects: tuple[tuple[float, float, float], ...] = (),
                 room: tuple[float, float, float, float] | None = None) -> None:
        self.objects = objects
        self.room = room
        self.x, self.y, self.yaw, self.t = 0.0, 0.0, 0.0, 0.0
        self.v = self.w = 0.0
        self.frames = frames
        self.ahead = ahead_m
        self.dt_s = dt_s
        self.commands: list[tuple[float, float]] = []
        self.renders: list[float] = []

    def step(self) -> None:
        """Advance one control period."""
        self.x += self.v * math.cos(self.yaw) * self.dt_s
        self.y += self.v * math.sin(self.yaw) * self.dt_s
        self.yaw = math.remainder(self.yaw + self.w * self.dt_s, math.tau)
        self.t += self.dt_s

    def camera(self, zoom: float = 1.0) -> Frame:
        self.renders.append(zoom)
        rgb = (np.full((240, 320, 3), 128, np.uint8) if self.frames is None
               else self.frames(self.yaw, zoom))
        hfov = math.degrees(2 * math.atan(math.tan(math.radians(40.0)) / zoom))
        return Frame(rgb, CameraIntrinsics(320, 240, hfov), self.t)

    def scan(self) -> LaserScan:
        ranges = np.full(181, 5.0, np.float32)
        angles = np.radians(np.arange(-90, 91, dtype=np.float64))
        if self.room is not None:
            x0, y0, x1, y1 = self.room
            c, s = np.cos(angles + self.yaw), np.sin(angles + self.yaw)
            with np.errstate(divide="ignore"):
                tx = np.where(c > 0, (x1 - self.x) / c, np.where(c < 0, (x0 - self.x) / c, np.inf))
                ty = np.where(s > 0, (y1 - self.y) / s, np.where(s < 0, (y0 - self.y) / s, np.inf))
            ranges = np.minimum(tx, ty).astype(np.float32)
        for ox, oy, radius in self.objects:
            dx, dy = ox - self.x, oy - self.y
            dist = math.hypot(dx, dy)
            bearing = math.remainder(math.atan2(dy, dx) - self.yaw, math.tau)
            half = math.asin(min(1.0, radius / max(dist, radius)))
            hit = np.abs(np.remainder(angles - bearing + math.pi, math.tau) - math.pi) <= half
            ranges[hit] = np.minimum(ranges[hit], max(0.02, dist - radius))
        if self.ahead is not None:
            ranges[85:96] = self.ahead(self.x)
        return LaserScan(ranges, -math.pi / 2, math.pi / 2, math.radians(1.0), 0.02, 30.0,
                         self.t)

    def odometry(self) -> Odometry:
        return Odometry(self.x, self.y, self.yaw, self.v, self.w, self.t)

    def drive(self, linear_mps: float, angular_radps: float) -> None:
        self.v, self.w = float(linear_mps), float(angular_radps)
        self.commands.append((self.v, self.w))

    def time_s(self) -> float:
        return self.t
