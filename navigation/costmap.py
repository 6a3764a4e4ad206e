"""Inflated cost map, in the manner of Nav2's inflation layer.

Every cell gets a cost from its distance ``d`` to the nearest occupied (or unknown) cell:
254 lethal (the obstacle itself), 253 inscribed (``d`` within the robot radius: the robot's
centre there would collide), then ``252 * exp(-k * (d - r_inscribed))`` out to the
inflation radius, and 0 beyond. Planners treat 253 and up as impassable and use the rest as
a soft push away from walls. Reference: Nav2 documentation, "Inflation Layer Parameters".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from navigation.occupancy_grid import GridGeometry, OccupancyGrid

LETHAL, INSCRIBED, MAX_NON_LETHAL = 254, 253, 252


@dataclass(frozen=True)
class CostMap(GridGeometry):
    """Costs 0..254 over a grid.

    Attributes:
        costs: (rows, cols) uint8.
        resolution_m: Cell side.
        origin_xy_m: Lower-left corner of cell (0, 0).
        robot_radius_m: Inscribed radius used for inflation.
        distance_m: (rows, cols) distance to the nearest obstacle.
    """

    costs: NDArray[np.uint8]
    resolution_m: float
    origin_xy_m: tuple[float, float]
    robot_radius_m: float
    distance_m: NDArray[np.float32]

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(self.costs.shape[0]), int(self.costs.shape[1]))

    @property
    def traversable(self) -> NDArray[np.bool_]:
        """Cells where the robot's centre may be."""
        return np.asarray(self.costs < INSCRIBED)

    def weights(self, cost_weight: float = 3.0) -> NDArray[np.float32]:
        """Per-cell A* weights: 1 + cost_weight * cost / 252 where passable, inf elsewhere."""
        w = 1.0 + cost_weight * self.costs.astype(np.float32) / MAX_NON_LETHAL
        return np.where(self.traversable, w, np.inf).astype(np.float32)


def edge_distance_m(cells: NDArray[np.floating], resolution_m: float) -> NDArray[np.float64]:
    """Metres to an obstacle's edge from distances in cells between cell centres.

    A cell's centre is within half a cell of its boundary, so half a cell comes off.
    """
    return np.maximum(np.asarray(cells, dtype=np.float64) * resolution_m - resolution_m / 2,
                      0.0)


def inflate(
    grid: OccupancyGrid,
    robot_radius_m: float = 0.22,
    inflation_radius_m: float = 0.6,
    cost_scaling: float = 6.0,
    unknown_is_obstacle: bool = True,
) -> CostMap:
    """Inflate an occupancy grid into a cost map.

    Args:
        grid: The occupancy grid.
        robot_radius_m: Inscribed radius of the robot (plus a small safety margin).
        inflation_radius_m: Beyond this distance the cost is 0.
        cost_scaling: Exponential decay rate per metre of the cost beyond the radius.
        unknown_is_obstacle: Treat never-observed cells as obstacles (they are outside the
            house, or behind furniture).

    Returns:
        The cost map.

    Raises:
        ValueError: If the radii are not 0 < robot radius <= inflation radius.
    """
    if not 0 < robot_radius_m <= inflation_radius_m:
        raise ValueError(f"need 0 < robot_radius_m <= inflation_radius_m, got {robot_radius_m}, "
                         f"{inflation_radius_m}")
    blocked = grid.occupied | (grid.unknown if unknown_is_obstacle else False)
    if blocked.any():
        distance = ndimage.distance_transform_edt(~blocked)
    else:
        distance = np.full(grid.shape, np.inf)
    distance = edge_distance_m(distance, grid.resolution_m)
    cost = MAX_NON_LETHAL * np.exp(-cost_scaling * (distance - robot_radius_m))
    costs = np.where(distance > inflation_radius_m, 0.0, np.minimum(cost, MAX_NON_LETHAL))
    costs = np.where(distance <= robot_radius_m, INSCRIBED, costs)
    costs = np.where(blocked, LETHAL, costs)
    return CostMap(
        costs=np.asarray(np.rint(costs), dtype=np.uint8),
        resolution_m=grid.resolution_m,
        origin_xy_m=grid.origin_xy_m,
        robot_radius_m=robot_radius_m,
        distance_m=np.asarray(np.where(blocked, 0.0, distance), dtype=np.float32),
    )
