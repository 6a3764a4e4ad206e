"""Goal sampling near a room's stored coordinate (the paper's Algorithm 1).

The paper perturbs the stored goal by a random offset "e < 5" in unstated map units. We
bound the offset in metres: the adjusted goal is the stored goal plus a uniform draw from a
disc of ``radius_m`` (0.5 m by default), redrawn until it lands on a traversable cell that
is connected to the robot's own cell (so a plan to it exists).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from navigation.astar import snap_to_traversable
from navigation.costmap import CostMap

DEFAULT_RADIUS_M = 0.5


class GoalSamplingError(ValueError):
    """No reachable free goal was found near the stored one."""


def sample_goal(
    stored_xy_m: tuple[float, float],
    costmap: CostMap,
    rng: np.random.Generator,
    radius_m: float = DEFAULT_RADIUS_M,
    reachable_from_xy_m: tuple[float, float] | None = None,
    max_tries: int = 200,
    snap_radius_m: float = 0.3,
) -> tuple[float, float]:
    """Algorithm 1: a random reachable free goal within ``radius_m`` of the stored goal.

    Args:
        stored_xy_m: The room's stored goal coordinate.
        costmap: Where the robot may stand.
        rng: Random source.
        radius_m: Bound on the offset (uniform over the disc).
        reachable_from_xy_m: If given, the goal must be connected to this point (or to the
            nearest traversable cell within ``snap_radius_m``, as the planner snaps a start:
            a robot pressed against an obstacle stands in its inflation).
        max_tries: Draws before giving up.
        snap_radius_m: See ``reachable_from_xy_m``.

    Returns:
        The adjusted goal (x, y).

    Raises:
        GoalSamplingError: If no draw lands on reachable free space.
    """
    free = costmap.traversable
    component = None
    if reachable_from_xy_m is not None:
        labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
        r, c = costmap.world_to_cell(*reachable_from_xy_m)
        snapped = snap_to_traversable(free, (r, c), snap_radius_m / costmap.resolution_m) \
            if costmap.in_bounds(r, c) else None
        if snapped is not None and labels[snapped] > 0:
            component = labels == labels[snapped]
        else:
            raise GoalSamplingError(f"the robot's position {reachable_from_xy_m} is not in free "
                                    "space; cannot judge reachability")
    for _ in range(max_tries):
        rho = radius_m * math.sqrt(rng.random())
        phi = rng.uniform(-math.pi, math.pi)
        x, y = stored_xy_m[0] + rho * math.cos(phi), stored_xy_m[1] + rho * math.sin(phi)
        r, c = costmap.world_to_cell(x, y)
        if not costmap.in_bounds(r, c) or not free[r, c]:
            continue
        if component is not None and not component[r, c]:
            continue
        return (x, y)
    raise GoalSamplingError(f"no route to a free goal within {radius_m} m of {stored_xy_m} "
                            f"({max_tries} draws)")
