"""Occupancy mapping with known poses: log-odds updates along each laser beam.

Each beam lowers the log-odds of the cells it passes through and raises that of the cell it
ends in (when it hit something). Reference: Thrun, Burgard, Fox, *Probabilistic Robotics*,
ch. 9.2 (occupancy grid mapping, inverse sensor model in log-odds form).
Units: metres and radians in the map frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from navigation.occupancy_grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


class LogOddsMapper:
    """Accumulates scans taken at known sensor poses into an occupancy grid.

    Args:
        extent_m: (x_min, y_min, x_max, y_max) the grid must cover.
        resolution_m: Cell side.
        margin_m: Extra border around the extent.
        l_occ: Log-odds added to a hit cell.
        l_free: Log-odds added to a cell a beam passed through (negative).
        clamp: Bounds of the accumulated log-odds, so the map can still change.
        max_free_m: Beams that hit nothing clear space only this far.

    Raises:
        ValueError: On a non-positive resolution or an empty extent.
    """

    def __init__(
        self,
        extent_m: tuple[float, float, float, float],
        resolution_m: float = 0.05,
        margin_m: float = 0.5,
        l_occ: float = 0.85,
        l_free: float = -0.4,
        clamp: tuple[float, float] = (-5.0, 5.0),
        max_free_m: float = 10.0,
    ) -> None:
        x0, y0, x1, y1 = extent_m
        if resolution_m <= 0 or x1 <= x0 or y1 <= y0:
            raise ValueError(f"need resolution_m > 0 and a non-empty extent, got {resolution_m}, "
                             f"{extent_m}")
        self.resolution_m = resolution_m
        self.origin_xy_m = (x0 - margin_m, y0 - margin_m)
        cols = math.ceil((x1 - x0 + 2 * margin_m) / resolution_m)
        rows = math.ceil((y1 - y0 + 2 * margin_m) / resolution_m)
        self.log_odds = np.zeros((rows, cols), dtype=np.float32)
        self.observed = np.zeros((rows, cols), dtype=bool)
        self.l_occ, self.l_free, self.clamp = l_occ, l_free, clamp
        self.max_free_m = max_free_m

    def integrate(
        self,
        sensor_xy_m: tuple[float, float],
        sensor_yaw_rad: float,
        ranges_m: NDArray[np.floating],
        angles_rad: NDArray[np.floating],
        range_max_m: float,
    ) -> None:
        """Fold one scan taken at a known sensor pose into the map.

        Args:
            sensor_xy_m: Sensor position in the map frame.
            sensor_yaw_rad: Sensor heading in the map frame.
            ranges_m: (N,) ranges.
            angles_rad: (N,) beam angles in the sensor frame.
            range_max_m: Readings at or beyond this hit nothing.
        """
        ranges = np.asarray(ranges_m, dtype=np.float64)
        angles = np.asarray(angles_rad, dtype=np.float64) + sensor_yaw_rad
        valid = np.isfinite(ranges)
        ranges, angles = ranges[valid], angles[valid]
        hit = ranges < range_max_m - 1e-6
        reach = np.where(hit, ranges, np.minimum(ranges, self.max_free_m))
        step = self.resolution_m / 2
        count = np.ceil(reach / step).astype(np.int64)
        beam = np.repeat(np.arange(len(reach)), count)
        offsets = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        t = offsets * step
        inside = t < reach[beam] - step  # stop short of the endpoint cell
        beam, t = beam[inside], t[inside]
        sx, sy = sensor_xy_m
        free_idx = self._flat(sx + t * np.cos(angles[beam]), sy + t * np.sin(angles[beam]))
        hit_idx = self._flat(sx + ranges[hit] * np.cos(angles[hit]),
                             sy + ranges[hit] * np.sin(angles[hit]))
        free_idx = np.setdiff1d(np.unique(free_idx), hit_idx)
        hit_idx = np.unique(hit_idx)
        flat = self.log_odds.reshape(-1)
        seen = self.observed.reshape(-1)
        flat[free_idx] += self.l_free
        flat[hit_idx] += self.l_occ
        seen[free_idx] = True
        seen[hit_idx] = True
        np.clip(self.log_odds, *self.clamp, out=self.log_odds)

    def grid(self, occupied_p: float = 0.65, free_p: float = 0.35) -> OccupancyGrid:
        """The map as a trinary occupancy grid (unknown where never observed)."""
        p = 1.0 - 1.0 / (1.0 + np.exp(self.log_odds))
        data = np.full(self.log_odds.shape, UNKNOWN, dtype=np.int8)
        data[self.observed & (p <= free_p)] = FREE
        data[self.observed & (p >= occupied_p)] = OCCUPIED
        return OccupancyGrid(data, self.resolution_m, self.origin_xy_m)

    def _flat(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.int64]:
        rows, cols = self.log_odds.shape
        c = np.floor((x - self.origin_xy_m[0]) / self.resolution_m).astype(np.int64)
        r = np.floor((y - self.origin_xy_m[1]) / self.resolution_m).astype(np.int64)
        ok = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        return np.asarray(r[ok] * cols + c[ok], dtype=np.int64)
