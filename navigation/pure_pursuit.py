"""Regulated pure pursuit path following with rotate-in-place and a laser safety stop.

Pure pursuit steers along the arc through a look-ahead point on the path, curvature
``2 sin(alpha) / L``. Regulation (Macenski et al., "Regulated Pure Pursuit for Robot Path
Tracking", 2023) slows on tight curvature and near the goal; the look-ahead grows with speed.
When the look-ahead point lies far off the heading the robot first turns in place. Speed and
acceleration are limited. If the laser sees something closer than the safety distance in a
cone ahead, the robot stops and reports BLOCKED. Input is the *estimated* pose only.
Units: metres, seconds, radians.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class FollowStatus(enum.Enum):
    """What the follower is doing."""

    RUNNING = "running"
    ARRIVED = "arrived"
    BLOCKED = "blocked"


@dataclass(frozen=True)
class FollowerConfig:
    """Follower limits and gains.

    Attributes:
        max_linear_mps: Top forward speed.
        max_angular_radps: Top turn rate.
        max_linear_accel_mps2: Forward acceleration limit.
        max_angular_accel_radps2: Turn-rate acceleration limit.
        lookahead_time_s: Look-ahead distance per unit speed.
        min_lookahead_m: Shortest look-ahead.
        max_lookahead_m: Longest look-ahead.
        rotate_to_heading_rad: Turn in place when the look-ahead point is further off.
        rotate_gain: Proportional gain of turning in place.
        min_turn_radius_m: Slow down on arcs tighter than this.
        approach_distance_m: Slow down within this distance of the goal.
        min_approach_mps: Slowest speed while approaching.
        goal_tolerance_m: Arrived within this distance of the last point.
        heading_tolerance_rad: With a goal heading, arrived within this of it.
        safety_distance_m: Stop if the laser reads less than this in the cone ahead.
        safety_half_angle_rad: Half-width of that cone.
    """

    max_linear_mps: float = 0.5
    max_angular_radps: float = 1.2
    max_linear_accel_mps2: float = 0.8
    max_angular_accel_radps2: float = 3.0
    lookahead_time_s: float = 1.0
    min_lookahead_m: float = 0.35
    max_lookahead_m: float = 0.8
    rotate_to_heading_rad: float = 0.8
    rotate_gain: float = 2.0
    min_turn_radius_m: float = 0.6
    approach_distance_m: float = 0.6
    min_approach_mps: float = 0.08
    goal_tolerance_m: float = 0.08
    heading_tolerance_rad: float = 0.1
    safety_distance_m: float = 0.2
    safety_half_angle_rad: float = 0.5

    def __post_init__(self) -> None:
        if not (self.max_linear_mps > 0 and self.max_angular_radps > 0):
            raise ValueError("follower speed limits must be > 0")
        if not 0 < self.min_lookahead_m <= self.max_lookahead_m:
            raise ValueError("need 0 < min_lookahead_m <= max_lookahead_m")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class PurePursuit:
    """Follows one path; call :meth:`step` once per control tick.

    Args:
        path_xy_m: (N, 2) waypoints in the map frame, start first (N >= 1).
        config: Limits and gains.
        goal_yaw_rad: Optional heading to turn to on arrival.

    Raises:
        ValueError: On an empty path.
    """

    def __init__(self, path_xy_m: NDArray[np.floating], config: FollowerConfig | None = None,
                 goal_yaw_rad: float | None = None) -> None:
        pts = np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("cannot follow an empty path")
        self.path = pts
        self.config = config or FollowerConfig()
        self.goal_yaw_rad = goal_yaw_rad
        seg = np.diff(pts, axis=0)
        self._seg_len = np.linalg.norm(seg, axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self._progress_m = 0.0
        self._cmd = (0.0, 0.0)
        self._at_position = False
        self.status = FollowStatus.RUNNING

    @property
    def remaining_m(self) -> float:
        """Path length left from the robot's projected progress."""
        return float(self._cum[-1] - self._progress_m)

    def _project(self, x: float, y: float) -> float:
        """Arc length of the closest path point at or after the current progress."""
        if len(self.path) == 1:
            return 0.0
        best_s, best_d = self._progress_m, math.inf
        window_end = self._progress_m + 1.5
        for i in range(len(self._seg_len)):
            if self._cum[i] > window_end:
                break
            if self._cum[i + 1] < self._progress_m or self._seg_len[i] == 0:
                continue
            a = self.path[i]
            d = self.path[i + 1] - a
            t = float(np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / self._seg_len[i] ** 2,
                              0.0, 1.0))
            s = self._cum[i] + t * self._seg_len[i]
            if s < self._progress_m:
                continue
            px, py = a + t * d
            dist = math.hypot(x - px, y - py)
            if dist < best_d:
                best_s, best_d = s, dist
        return best_s

    def _point_at(self, s: float) -> tuple[float, float]:
        s = min(max(s, 0.0), float(self._cum[-1]))
        i = int(np.searchsorted(self._cum, s, side="right") - 1)
        i = min(i, len(self._seg_len) - 1) if len(self._seg_len) else 0
        if len(self._seg_len) == 0 or self._seg_len[i] == 0:
            return float(self.path[min(i + 1, len(self.path) - 1)][0]), float(
                self.path[min(i + 1, len(self.path) - 1)][1])
        t = (s - self._cum[i]) / self._seg_len[i]
        p = self.path[i] + t * (self.path[i + 1] - self.path[i])
        return float(p[0]), float(p[1])

    def _limit(self, v: float, w: float, dt_s: float) -> tuple[float, float]:
        c = self.config
        v0, w0 = self._cmd
        dv, dw = c.max_linear_accel_mps2 * dt_s, c.max_angular_accel_radps2 * dt_s
        v = float(np.clip(v, v0 - dv, v0 + dv))
        w = float(np.clip(w, w0 - dw, w0 + dw))
        v = float(np.clip(v, -c.max_linear_mps, c.max_linear_mps))
        w = float(np.clip(w, -c.max_angular_radps, c.max_angular_radps))
        self._cmd = (v, w)
        return v, w

    def blocked(self, ranges_m: NDArray[np.floating] | None,
                angles_rad: NDArray[np.floating] | None) -> bool:
        """True if the laser reads an obstacle inside the safety cone ahead."""
        if ranges_m is None or angles_rad is None:
            return False
        r, a = np.asarray(ranges_m), np.asarray(angles_rad)
        cone = np.abs(a) <= self.config.safety_half_angle_rad
        return bool(np.any(r[cone] < self.config.safety_distance_m))

    def step(self, pose: tuple[float, float, float], dt_s: float,
             ranges_m: NDArray[np.floating] | None = None,
             angles_rad: NDArray[np.floating] | None = None) -> tuple[float, float]:
        """One control tick.

        Args:
            pose: Estimated (x, y, yaw) in the map frame.
            dt_s: Time since the last tick.
            ranges_m: Laser ranges for the safety stop (optional).
            angles_rad: Their angles in the robot frame.

        Returns:
            (linear m/s, angular rad/s); ``status`` says whether it is done.
        """
        c = self.config
        x, y, yaw = pose
        gx, gy = self.path[-1]
        to_goal = math.hypot(gx - x, gy - y)
        if self._at_position or to_goal <= c.goal_tolerance_m:
            self._at_position = True
            if self.goal_yaw_rad is None:
                self.status = FollowStatus.ARRIVED
                self._cmd = (0.0, 0.0)
                return 0.0, 0.0
            err = _wrap(self.goal_yaw_rad - yaw)
            if abs(err) <= c.heading_tolerance_rad:
                self.status = FollowStatus.ARRIVED
                self._cmd = (0.0, 0.0)
                return 0.0, 0.0
            return self._limit(0.0, c.rotate_gain * err, dt_s)
        self._progress_m = self._project(x, y)
        v_now = abs(self._cmd[0])
        look = float(np.clip(v_now * c.lookahead_time_s, c.min_lookahead_m, c.max_lookahead_m))
        lx, ly = self._point_at(self._progress_m + look)
        if to_goal < look:
            lx, ly = gx, gy
        alpha = _wrap(math.atan2(ly - y, lx - x) - yaw)
        if abs(alpha) > c.rotate_to_heading_rad:
            self.status = FollowStatus.RUNNING
            return self._limit(0.0, c.rotate_gain * alpha, dt_s)
        if self.blocked(ranges_m, angles_rad):
            self.status = FollowStatus.BLOCKED
            self._cmd = (0.0, 0.0)
            return 0.0, 0.0
        self.status = FollowStatus.RUNNING
        dist = max(math.hypot(lx - x, ly - y), 1e-6)
        curvature = 2.0 * math.sin(alpha) / dist
        v = c.max_linear_mps
        if abs(curvature) > 1e-9 and 1.0 / abs(curvature) < c.min_turn_radius_m:
            v *= (1.0 / abs(curvature)) / c.min_turn_radius_m
        if to_goal < c.approach_distance_m:
            v = min(v, max(c.min_approach_mps, c.max_linear_mps * to_goal / c.approach_distance_m))
        v = max(v, c.min_approach_mps)
        w = v * curvature
        if abs(w) > c.max_angular_radps:  # keep the arc: slow down rather than cut the turn
            v *= c.max_angular_radps / abs(w)
            w = math.copysign(c.max_angular_radps, w)
        return self._limit(v, w, dt_s)
