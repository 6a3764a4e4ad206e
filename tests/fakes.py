"""A fake robot implementing the robot interface, for behaviour tests without a simulator."""

from __future__ import annotations

import math

import numpy as np

from sim_world.interface import ArmState, CameraIntrinsics, Frame, LaserScan, Odometry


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


class FakeArmedRobot(FakeRobot):
    """A FakeRobot with an arm: the cup moves towards its target a step a period.

    A fruit, fixed in the base frame as a ball, presses the cup's contact switch when the
    cup's face reaches its top within its radius; with the suction on the cup seals on it
    (unless ``seals`` is False, a fruit that slips) and the fruit then goes with the cup.

    Args:
        fruit: (x_m, y_m, top_m, radius_m) of the fruit in the base frame, or None.
        seals: Whether the cup seals on the fruit it touches.
        reach_m: The arm reaches points this near its shoulder at (0.14, 0, 0.5).
        speed_m: How far the cup moves in a control period.
    """

    SHOULDER_M = (0.14, 0.0, 0.5)
    STOW_M = (-0.04, 0.0, 0.30)

    def __init__(self, fruit: tuple[float, float, float, float] | None = (0.45, 0.0, 0.08, 0.04),
                 seals: bool = True, reach_m: float = 0.7, speed_m: float = 0.05,
                 **kwargs) -> None:
        super().__init__(**kwargs)
        self.fruit, self.seals, self.reach_m, self.speed_m = fruit, seals, reach_m, speed_m
        self.tip = self.target = self.STOW_M
        self.suction_on = self.holding = False
        self.moves: list[tuple[float, float, float]] = []

    def arm_to(self, x_m: float, y_m: float, z_m: float) -> bool:
        if math.dist((x_m, y_m, z_m), self.SHOULDER_M) > self.reach_m or z_m < 0:
            return False
        self.target = (x_m, y_m, z_m)
        self.moves.append(self.target)
        return True

    def arm_stow(self) -> None:
        self.target = self.STOW_M

    def suction(self, on: bool) -> None:
        self.suction_on = on
        self.holding = self.holding and on

    def touching(self) -> bool:
        if self.holding:
            return True
        if self.fruit is None:
            return False
        x, y, top, radius = self.fruit
        return math.hypot(self.tip[0] - x, self.tip[1] - y) <= radius and self.tip[2] <= top + 1e-3

    def arm_state(self) -> ArmState:
        return ArmState(self.tip, math.dist(self.tip, self.target) > 1e-4, self.touching(),
                        self.holding, self.t)

    def step(self) -> None:
        super().step()
        gap = math.dist(self.tip, self.target)
        if gap > 0:
            f = min(1.0, self.speed_m / gap)
            tip = tuple(a + (b - a) * f for a, b in zip(self.tip, self.target, strict=False))
            if self.fruit is not None and not self.holding:
                x, y, top, radius = self.fruit
                if math.hypot(tip[0] - x, tip[1] - y) <= radius:  # the fruit stops the cup
                    tip = (tip[0], tip[1], max(tip[2], top))
            self.tip = tip  # type: ignore[assignment]
        if self.suction_on and self.seals and self.touching():
            self.holding = True
