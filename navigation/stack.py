"""The navigation stack: map, cost map, A* planner with smoothing, localiser, follower settings.

One stack serves one robot in one run (the particle filter holds the run's state); the cost
map and planner are shared with the next run's stack. Obstacles the laser finds and the map
lacks can be marked for later plans. Pure navigation: no py_trees, pybullet or torch.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from navigation.astar import CostMapPlanner
from navigation.costmap import CostMap, inflate
from navigation.localiser import Localiser
from navigation.occupancy_grid import OccupancyGrid
from navigation.pure_pursuit import FollowerConfig
from navigation.smoothing import convex_corner_cells, smooth

SMOOTHING_MAX_COST = 128  # segments of a smoothed path keep to cells at or under this cost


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

    def __post_init__(self) -> None:
        self.localiser = Localiser(self.grid, self.rng)
        self._plan_on(self.grid)
        self._static = (self.costmap, self.planner, self.smooth_free, self.corners)
        self._marked_grid: OccupancyGrid = self.grid
        self.marked = 0

    def _plan_on(self, grid: OccupancyGrid) -> None:
        self.costmap: CostMap = inflate(grid)
        self.planner = CostMapPlanner(self.costmap)
        self.smooth_free = self.costmap.costs <= SMOOTHING_MAX_COST
        self.corners = convex_corner_cells(self.smooth_free)

    def with_new_localiser(self, rng: np.random.Generator) -> NavigationStack:
        """The same map, cost map and planner with a fresh localiser (for another run).

        Obstacles marked during a run are forgotten: the new stack plans on the static map.
        """
        stack = copy.copy(self)
        stack.rng = rng
        stack.localiser = Localiser(self.grid, rng)
        stack.costmap, stack.planner, stack.smooth_free, stack.corners = self._static
        stack._marked_grid = self.grid
        stack.marked = 0
        return stack

    def mark_obstacles(self, points_xy: np.ndarray) -> int:
        """Mark laser-seen obstacles the map lacks (a fruit on the floor) for later plans.

        The cost map is re-inflated with them; the localiser keeps the static map (they
        are not landmarks). Returns how many new cells were marked.

        Args:
            points_xy: (N, 2) map-frame points of laser returns.
        """
        data = self._marked_grid.data.copy()
        rows, cols = data.shape
        new = 0
        for x, y in np.asarray(points_xy, dtype=np.float64).reshape(-1, 2):
            r, c = self.grid.world_to_cell(float(x), float(y))
            if 0 <= r < rows and 0 <= c < cols and data[r, c] < 50:
                data[r, c] = 100
                new += 1
        if new:
            self._marked_grid = OccupancyGrid(data, self.grid.resolution_m,
                                              self.grid.origin_xy_m)
            self._plan_on(self._marked_grid)
            self.marked += new
        return new

    def smoothed_path(self, start_xy: tuple[float, float], goal_xy: tuple[float, float]
                      ) -> np.ndarray | None:
        """A* then any-angle smoothing; (M, 2) map-frame points or None."""
        path = self.planner.plan(start_xy, goal_xy)
        if path is None:
            return None
        return self.costmap.cells_to_world(smooth(path.cells, self.smooth_free, self.corners))
