"""The localiser service: a particle filter fed with odometry and laser scans.

It turns odometry increments into motion updates and scans into measurement updates,
skipping measurement updates while the robot stands still (repeated identical scans would
make the filter overconfident), except once every ``idle_update_s`` so that a robot moved
without its knowledge is still noticed. An odometry increment faster than the base can move
is a jump (a glitch of the encoders or a reset): it is counted, not applied as motion, and
the particles are scattered by its size for the scan to settle. Plain tuples in and out: no
simulator types.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from navigation.occupancy_grid import OccupancyGrid
from navigation.particle_filter import FilterConfig, ParticleFilter


@dataclass(frozen=True)
class LocaliserConfig:
    """When to update.

    Attributes:
        min_translation_m: Measurement update after this much motion...
        min_rotation_rad: ...or this much turning...
        idle_update_s: ...or this long without one.
        max_speed_mps: Odometry faster than this (plus ``jump_slack_m``) is a jump.
        max_turn_radps: Odometry turning faster than this (plus ``jump_slack_rad``) is one.
        jump_slack_m: See ``max_speed_mps``.
        jump_slack_rad: See ``max_turn_radps``.
        filter: The particle filter's settings.
    """

    min_translation_m: float = 0.02
    min_rotation_rad: float = 0.03
    idle_update_s: float = 0.5
    max_speed_mps: float = 1.5
    max_turn_radps: float = 4.0
    jump_slack_m: float = 0.05
    jump_slack_rad: float = 0.1
    filter: FilterConfig = field(default_factory=FilterConfig)


class Localiser:
    """Tracks the robot's map-frame pose.

    Args:
        grid: The map.
        rng: Random source of the filter.
        config: Settings.
    """

    def __init__(self, grid: OccupancyGrid, rng: np.random.Generator,
                 config: LocaliserConfig | None = None) -> None:
        self.config = config or LocaliserConfig()
        self.filter = ParticleFilter(grid, rng, self.config.filter)
        self._odom: tuple[float, float, float] | None = None
        self._since_update = (0.0, 0.0)
        self._last_update_s = -math.inf
        self._stamp_s: float | None = None
        self.jumps = 0
        """Odometry increments beyond what the base can do, so far."""
        self.pose = np.zeros(3)
        self.covariance = np.eye(3)

    def start_at(self, x_m: float, y_m: float, yaw_rad: float,
                 std: tuple[float, float, float] = (0.1, 0.1, 0.1)) -> None:
        """Initialise around a known pose."""
        self.filter.initialise_pose(x_m, y_m, yaw_rad, std)
        self._refresh()

    def start_global(self) -> None:
        """Initialise with no idea where the robot is."""
        self.filter.initialise_global()
        self._refresh()

    def step(self, odom_xyyaw: tuple[float, float, float], ranges_m: NDArray[np.floating],
             angles_rad: NDArray[np.floating], stamp_s: float) -> bool:
        """Fold in this tick's odometry and scan; returns True if a measurement was used."""
        if self._odom is not None:
            dx = math.hypot(odom_xyyaw[0] - self._odom[0], odom_xyyaw[1] - self._odom[1])
            da = abs((odom_xyyaw[2] - self._odom[2] + math.pi) % (2 * math.pi) - math.pi)
            if self._is_jump(dx, da, stamp_s):
                self.jumps += 1
                self.filter.diffuse((dx, dx, da))
            else:
                self.filter.predict(self._odom, odom_xyyaw)
            self._since_update = (self._since_update[0] + dx, self._since_update[1] + da)
        self._odom, self._stamp_s = odom_xyyaw, stamp_s
        moved = (self._since_update[0] >= self.config.min_translation_m
                 or self._since_update[1] >= self.config.min_rotation_rad)
        if not (moved or stamp_s - self._last_update_s >= self.config.idle_update_s):
            self._refresh()
            return False
        self.filter.update(ranges_m, angles_rad)
        self._since_update = (0.0, 0.0)
        self._last_update_s = stamp_s
        self._refresh()
        return True

    def _is_jump(self, dx_m: float, da_rad: float, stamp_s: float) -> bool:
        """Whether an odometry increment is beyond what the base can do since the last one."""
        c = self.config
        dt = max(0.0, stamp_s - self._stamp_s) if self._stamp_s is not None else 0.0
        return (dx_m > c.max_speed_mps * dt + c.jump_slack_m
                or da_rad > c.max_turn_radps * dt + c.jump_slack_rad)

    def _refresh(self) -> None:
        self.pose, self.covariance = self.filter.estimate()
