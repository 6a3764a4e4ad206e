"""Obstacles the map lacks, marked and cleared from the live laser (Nav2's obstacle layer).

Each scan marks the cells its beams end in, where the static map has nothing near, and
clears the cells its beams pass through, so a box that is moved away stops blocking plans.
A scan only marks and clears while it fits the map (most of its returns fall on the map's
own obstacles): a robot that is lost, after a kidnap, would otherwise paint the walls it
sees in the wrong place as new obstacles. Pure navigation: no py_trees or pybullet.

Reference: Nav2 documentation, "Obstacle Layer Parameters" (marking, clearing by
raytracing, ``obstacle_max_range``, ``raytrace_max_range``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from navigation.occupancy_grid import OCCUPIED, OccupancyGrid


@dataclass(frozen=True)
class ObstacleLayerConfig:
    """How the laser marks and clears.

    Attributes:
        mark_range_m: Returns farther than this mark nothing (Nav2's obstacle_max_range).
        clear_range_m: Beams clear the cells they pass through up to this far.
        map_tolerance_m: A return this near one of the map's own obstacles is that obstacle
            (the pose estimate's error), not a new one.
        hits_to_mark: Scans that must end in a cell before it is marked (range noise).
        min_map_fit: Share of the finite returns that must fall on the map's obstacles for a
            scan to mark or clear anything.
    """

    mark_range_m: float = 2.5
    clear_range_m: float = 3.0
    map_tolerance_m: float = 0.15
    hits_to_mark: int = 2
    min_map_fit: float = 0.5

    def __post_init__(self) -> None:
        if not 0 < self.mark_range_m <= self.clear_range_m:
            raise ValueError("obstacle layer needs 0 < mark_range_m <= clear_range_m")
        if self.hits_to_mark < 1 or not 0 <= self.min_map_fit <= 1:
            raise ValueError("obstacle layer needs hits_to_mark >= 1, min_map_fit in 0..1")


class ObstacleLayer:
    """Marked cells over a static occupancy grid.

    Args:
        grid: The static map.
        config: Marking and clearing settings.
    """

    def __init__(self, grid: OccupancyGrid, config: ObstacleLayerConfig | None = None) -> None:
        self.grid = grid
        self.config = config or ObstacleLayerConfig()
        mapped = grid.occupied
        self._near_map = (ndimage.distance_transform_edt(~mapped) * grid.resolution_m
                          <= self.config.map_tolerance_m) if mapped.any() else mapped
        self.hits = np.zeros(grid.shape, dtype=np.int16)
        self.marked = np.zeros(grid.shape, dtype=bool)
        self.last_fit: float | None = None
        """The last scan's share of returns on the map's obstacles (None before any)."""

    def _cells(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat indexes of the in-bounds cells of (N, 2) points, without duplicates."""
        return np.unique(self._flat_cells(xy[:, 0], xy[:, 1]))

    def _flat_cells(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat indexes of the in-bounds cells of points, one per point inside the grid."""
        r, c = self.grid.cells_inside(x, y)
        return r * self.grid.shape[1] + c

    def update(self, lidar_pose: tuple[float, float, float], ranges_m: NDArray[np.floating],
               angles_rad: NDArray[np.floating]) -> bool:
        """Fold one scan in; True when the marked cells changed.

        Args:
            lidar_pose: The lidar's map-frame (x, y, yaw), from the pose estimate.
            ranges_m: Beam ranges (non-finite beams are ignored).
            angles_rad: Beam angles from the lidar's heading.
        """
        ranges = np.asarray(ranges_m, dtype=np.float64)
        finite = np.isfinite(ranges)
        if not finite.any():
            return False
        cfg = self.config
        lidar_xy = lidar_pose[:2]
        heading = lidar_pose[2] + np.asarray(angles_rad, dtype=np.float64)[finite]
        r = ranges[finite]
        direction = np.stack([np.cos(heading), np.sin(heading)], axis=1)
        ends = np.asarray(lidar_xy) + direction * r[:, None]
        end_cells = self._cells(ends)
        near_map = self._near_map.ravel()
        self.last_fit = float(near_map[end_cells].mean()) if end_cells.size else 0.0
        if self.last_fit < cfg.min_map_fit:
            return False
        hits, marked = self.hits.ravel(), self.marked.ravel()
        # Clear along each beam, stopping a cell and a half short of where it ends.
        step = self.grid.resolution_m / 2
        reach = np.minimum(r, cfg.clear_range_m) - 1.5 * self.grid.resolution_m
        samples = np.arange(step, cfg.clear_range_m, step)
        beam, sample = np.nonzero(samples[None, :] < reach[:, None])
        along = samples[sample]
        passed = self._flat_cells(lidar_xy[0] + direction[beam, 0] * along,
                                  lidar_xy[1] + direction[beam, 1] * along)
        close = ends[r <= cfg.mark_range_m]
        new = self._cells(close)
        new = new[~near_map[new]]
        touched = np.concatenate([passed, new])
        before = marked[touched]
        hits[passed] = 0
        marked[passed] = False
        hits[new] += 1
        marked[new[hits[new] >= cfg.hits_to_mark]] = True
        return bool((marked[touched] != before).any())

    def mark_points(self, points_xy: NDArray[np.floating]) -> int:
        """Mark points outright (what blocked the robot); returns how many cells were new."""
        cells = self._cells(np.asarray(points_xy, dtype=np.float64).reshape(-1, 2))
        marked = self.marked.ravel()
        cells = cells[~marked[cells] & (self.grid.data.ravel()[cells] < 50)]
        marked[cells] = True
        self.hits.ravel()[cells] = self.config.hits_to_mark
        return int(cells.size)

    def combined(self) -> OccupancyGrid:
        """The static map with the marked cells occupied."""
        data = np.where(self.marked, np.int8(OCCUPIED), self.grid.data).astype(self.grid.data.dtype)
        return OccupancyGrid(data, self.grid.resolution_m, self.grid.origin_xy_m)
