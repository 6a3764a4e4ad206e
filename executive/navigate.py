"""Drive a robot to a goal with the navigation stack, without a behaviour tree.

Used by `imagine map`-style tools, the navigation benchmark and integration tests; the
fetch tree does the same through its behaviours. It reads only the robot interface (camera
not needed): odometry and laser in, velocity out. ``step`` advances the world.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from navigation.astar import CostMapPlanner
from navigation.costmap import CostMap, inflate
from navigation.localiser import Localiser
from navigation.occupancy_grid import OccupancyGrid
from navigation.pure_pursuit import FollowerConfig, FollowStatus, PurePursuit
from navigation.smoothing import convex_corner_cells, smooth
from sim_world.interface import Robot

CONTROL_HZ = 10.0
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


@dataclass
class DriveResult:
    """How a drive ended."""

    status: FollowStatus | None
    sim_time_s: float
    reason: str = ""


def localise_tick(robot: Robot, stack: NavigationStack) -> tuple[np.ndarray, np.ndarray]:
    """Read odometry and laser once and update the localiser; returns the scan."""
    odo = robot.odometry()
    scan = robot.scan()
    stack.localiser.step((odo.x_m, odo.y_m, odo.yaw_rad), scan.ranges_m, scan.angles_rad,
                         odo.stamp_s)
    return scan.ranges_m, scan.angles_rad


def drive_to(robot: Robot, step: Callable[[float], None], stack: NavigationStack,
             goal_xy: tuple[float, float], timeout_s: float = 120.0,
             on_tick: Callable[[], None] | None = None) -> DriveResult:
    """Plan from the estimated pose and follow the path until arrival, a block or timeout."""
    dt = 1.0 / CONTROL_HZ
    start_t = robot.time_s()
    ranges, angles = localise_tick(robot, stack)
    pose = stack.localiser.pose
    points = stack.smoothed_path((float(pose[0]), float(pose[1])), goal_xy)
    if points is None:
        return DriveResult(None, 0.0, "no path")
    follower = PurePursuit(points, stack.follower)
    while robot.time_s() - start_t < timeout_s:
        pose = stack.localiser.pose
        v, w = follower.step((float(pose[0]), float(pose[1]), float(pose[2])), dt, ranges, angles)
        if follower.status is FollowStatus.ARRIVED:
            break
        robot.drive(v, w)
        step(dt)
        ranges, angles = localise_tick(robot, stack)
        if on_tick is not None:
            on_tick()
    else:
        robot.drive(0.0, 0.0)
        return DriveResult(follower.status, robot.time_s() - start_t, "timeout")
    robot.drive(0.0, 0.0)
    return DriveResult(follower.status, robot.time_s() - start_t)
