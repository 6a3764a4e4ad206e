"""The navigation stack: map, cost map, A* planner with smoothing, localiser, follower settings.

One stack serves one robot in one run (the particle filter and the obstacle layer hold the
run's state); the static cost map and planner are shared with the next run's stack. Obstacles
the laser finds and the map lacks go into the obstacle layer, and the cost map and planner
are rebuilt from the map and the layer when next asked for after the layer changed
(``revision`` counts the changes, so a path can tell it was planned on an older map; a turn
in place that changes the layer on every scan rebuilds nothing). Pure navigation: no
py_trees, pybullet or torch.
"""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass, field

import numpy as np

from navigation.astar import CostMapPlanner
from navigation.costmap import INSCRIBED, CostMap, edge_distance_m, inflate
from navigation.localiser import Localiser
from navigation.obstacle_layer import ObstacleLayer, ObstacleLayerConfig
from navigation.occupancy_grid import OccupancyGrid
from navigation.pure_pursuit import FollowerConfig
from navigation.smoothing import convex_corner_cells, smooth

SMOOTHING_MAX_COST = 128  # segments of a smoothed path keep to cells at or under this cost


@dataclass(frozen=True)
class _Planned:
    """What the plans use, built from one occupancy grid."""

    costmap: CostMap
    planner: CostMapPlanner
    smooth_free: np.ndarray
    corners: np.ndarray


def _plan_on(grid: OccupancyGrid) -> _Planned:
    costmap = inflate(grid)
    smooth_free = costmap.costs <= SMOOTHING_MAX_COST
    return _Planned(costmap, CostMapPlanner(costmap), smooth_free,
                    convex_corner_cells(smooth_free))


@dataclass
class NavigationStack:
    """Map, cost map, planner and localiser for one robot.

    Args:
        grid: The occupancy grid.
        rng: Random source of the localiser.
    """

    grid: OccupancyGrid
    rng: np.random.Generator
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    obstacles: ObstacleLayerConfig = field(default_factory=ObstacleLayerConfig)

    def __post_init__(self) -> None:
        self.localiser = Localiser(self.grid, self.rng)
        self._static = _plan_on(self.grid)
        self._planned: _Planned | None = self._static
        self.layer = ObstacleLayer(self.grid, self.obstacles)
        self.revision = 0

    @property
    def _current(self) -> _Planned:
        if self._planned is None:  # the layer changed since the last rebuild
            self._planned = _plan_on(self.layer.combined())
        return self._planned

    @property
    def costmap(self) -> CostMap:
        """The cost map of the map and the obstacles the layer holds now."""
        return self._current.costmap

    @property
    def planner(self) -> CostMapPlanner:
        """A* on :attr:`costmap`."""
        return self._current.planner

    @property
    def smooth_free(self) -> np.ndarray:
        """Cells a smoothed path's segments may cross."""
        return self._current.smooth_free

    @property
    def corners(self) -> np.ndarray:
        """The convex corners of :attr:`smooth_free` (the smoothing's visibility nodes)."""
        return self._current.corners

    def with_new_localiser(self, rng: np.random.Generator) -> NavigationStack:
        """The same map, cost map and planner with a fresh localiser (for another run).

        Obstacles marked during a run are forgotten: the new stack plans on the static map.
        """
        stack = copy.copy(self)
        stack.rng = rng
        stack.localiser = Localiser(self.grid, rng)
        stack._planned = self._static
        stack.layer = ObstacleLayer(self.grid, self.obstacles)
        stack.revision = 0
        return stack

    @property
    def marked(self) -> int:
        """Cells the obstacle layer holds now."""
        return int(self.layer.marked.sum())

    def observe(self, lidar_pose: tuple[float, float, float], ranges_m: np.ndarray,
                angles_rad: np.ndarray) -> bool:
        """Fold a scan into the obstacle layer; True when the plans' cost map changed.

        The localiser keeps the static map: what the layer marks is not a landmark.

        Args:
            lidar_pose: The lidar's (x, y, yaw) in the map frame, from the pose estimate.
            ranges_m: Beam ranges.
            angles_rad: Beam angles from the lidar's heading.
        """
        if not self.layer.update(lidar_pose, ranges_m, angles_rad):
            return False
        self._layer_changed()
        return True

    def mark_obstacles(self, points_xy: np.ndarray) -> int:
        """Mark laser returns outright (what blocks the robot); returns how many cells were new.

        Args:
            points_xy: (N, 2) map-frame points of laser returns.
        """
        new = self.layer.mark_points(points_xy)
        if new:
            self._layer_changed()
        return new

    def _layer_changed(self) -> None:
        self._planned = None  # rebuilt by the next use
        self.revision += 1

    def blocked_ahead(self, points_xy: np.ndarray, from_xy: tuple[float, float],
                      skip_m: float = 0.3) -> bool:
        """Whether the rest of a path crosses a cell the robot may not be in.

        The rest: from the path's point nearest ``from_xy`` on, less its first ``skip_m``
        (the robot's own surroundings), on the current cost map (tested without building it).
        """
        dense = densify(np.asarray(points_xy, dtype=np.float64).reshape(-1, 2),
                        self.grid.resolution_m / 2)
        nearest = int(np.argmin(np.hypot(*(dense - np.asarray(from_xy)).T)))
        ahead = dense[nearest:]
        travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ahead, axis=0).T))])
        return bool(self.untraversable(ahead[travelled >= skip_m]).any())

    def untraversable(self, points_xy: np.ndarray) -> np.ndarray:
        """Per in-bounds point, whether the current cost map forbids the robot's centre there.

        The same test as ``~costmap.traversable`` on the map with the layer's marks, got from
        the static cost map and the distance to the nearest marked cell, so that checking a
        path after each change of the layer does not inflate the whole map again.
        """
        static = self._static.costmap
        res = static.resolution_m
        r, c = static.cells_inside(points_xy[:, 0], points_xy[:, 1])
        out = static.costs[r, c] >= INSCRIBED
        marked = np.argwhere(self.layer.marked)
        reach = int(np.ceil((static.robot_radius_m + res) / res)) + 1
        if len(r) and len(marked):
            near = ((marked[:, 0] >= r.min() - reach) & (marked[:, 0] <= r.max() + reach)
                    & (marked[:, 1] >= c.min() - reach) & (marked[:, 1] <= c.max() + reach))
            marked = marked[near]
        if len(r) and len(marked):
            squared = ((r[:, None] - marked[None, :, 0]) ** 2
                       + (c[:, None] - marked[None, :, 1]) ** 2).min(axis=1)
            distance = edge_distance_m(np.sqrt(squared.astype(np.float64)), res)
            out |= distance <= static.robot_radius_m
        return np.asarray(out)

    def smoothed_path(self, start_xy: tuple[float, float], goal_xy: tuple[float, float]
                      ) -> np.ndarray | None:
        """A* then any-angle smoothing; (M, 2) map-frame points or None."""
        path = self.planner.plan(start_xy, goal_xy)
        if path is None:
            return None
        return self.costmap.cells_to_world(smooth(path.cells, self.smooth_free, self.corners))


def densify(points: np.ndarray, step_m: float) -> np.ndarray:
    """A polyline's points with extra points on each segment at most ``step_m`` apart."""
    if len(points) < 2:
        return points
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)
