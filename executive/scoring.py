"""Scoring a run against the world's ground truth: what it stopped at, and how directly.

Ground truth is read here for the summary and the evaluation, never by the tree. In reach
(DESIGN.md, "Precise meanings"): the robot's centre within ``REACHED_M`` of the fruit's centre
and the fruit within ``FACING_RAD`` of its heading.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from navigation.geodesic import shortest_to_region_m
from sim_world.world import World

REACHED_M = 0.5
FACING_RAD = math.radians(30.0)
SCORING_RESOLUTION_M = 0.05


def chosen_object(rows: list[dict[str, float]]) -> int | None:
    """The fruit the robot stopped at: the one it faces most directly, if any is in reach.

    In reach: within ``REACHED_M`` (robot centre to fruit centre, in the plane) and
    ``FACING_RAD`` of the robot's heading. Not the nearest of those: a robot pointed straight
    at an apple 0.45 m ahead stopped at the apple, even with a banana nearer to its side.

    Args:
        rows: Per fruit, ``distance_m`` and ``bearing_deg`` (from the robot's heading).

    Returns:
        The index into ``rows``, or None when no fruit is within reach and in front.
    """
    near = [i for i, r in enumerate(rows) if r["distance_m"] <= REACHED_M
            and abs(math.radians(r["bearing_deg"])) <= FACING_RAD]
    return min(near, key=lambda i: abs(rows[i]["bearing_deg"])) if near else None


def score_against_ground_truth(world: World, expected: int | None
                               ) -> tuple[bool | None, int | None, list[dict[str, float]]]:
    """(target_reached, chosen_object, per-object distance and bearing) from ground truth.

    The chosen object is :func:`chosen_object`'s; the target is reached when it is the
    expected one. With no object expected, target_reached is None.
    """
    x, y, yaw = world.robot_pose()
    rows = []
    for obj in world.objects:
        dx, dy = obj.placed.x_m - x, obj.placed.y_m - y
        rows.append({"distance_m": round(math.hypot(dx, dy), 3),
                     "bearing_deg": round(math.degrees(math.remainder(math.atan2(dy, dx) - yaw,
                                                                      math.tau)), 1)})
    chosen = chosen_object(rows)
    reached = None if expected is None or expected < 0 else chosen == expected
    return reached, chosen, rows


CLAIMED_M = 0.35
"""A fruit is the one the robot's claim is about where it lies this near the robot's own
estimate of the object's place."""


def claimed_object(world: World, estimate_xy: tuple[float, float] | None) -> int | None:
    """The fruit the robot's last estimate of its object's place is about (ground truth).

    The nearest fruit within ``CLAIMED_M`` of the estimate (the table point of
    ``/approach/support``, else the match's place), or None: an ``out_of_reach`` is right
    only about the commanded fruit.
    """
    if estimate_xy is None:
        return None
    gaps = [math.dist(estimate_xy, (o.placed.x_m, o.placed.y_m)) for o in world.objects]
    best = min(range(len(gaps)), key=gaps.__getitem__, default=None)
    return best if best is not None and gaps[best] <= CLAIMED_M else None


def shortest_reach_m(world: World, target: int) -> float | None:
    """Length of the shortest driveable path from the start into reach of a fruit.

    Over the world's true free space (walls, furniture and the scenario's obstacles, cleared
    by the robot's radius); None when no free pose is in reach of it.
    """
    res = SCORING_RESOLUTION_M
    free, gx, gy = world.free_cells(res)
    x0, y0 = world.layout.extent.x_min_m, world.layout.extent.y_min_m
    sx, sy, _ = world.scenario.robot_start
    obj = world.objects[target].placed
    region = np.hypot(gx - obj.x_m, gy - obj.y_m) <= REACHED_M
    start = (int((sy - y0) / res), int((sx - x0) / res))
    return shortest_to_region_m(free, res, start, region)


def path_efficiency(world: World, summary: dict[str, Any], driven_to_reach_m: float | None = None
                    ) -> dict[str, Any]:
    """``path_length_m``, ``collisions``, ``spl`` and ``target_reachable`` for a summary.

    ``driven_to_reach_m``: what was driven until the reach, where the run went on (a
    delivery); SPL counts that, and ``path_length_m`` the whole run.

    ``target_reachable``: whether any free pose has the commanded fruit in reach (None where
    no fruit is commanded or the scenario must end otherwise); ``out_of_reach`` is right only
    where it is False (DESIGN.md, "Precise meanings").

    SPL (Anderson et al. 2018): success x shortest / max(driven, shortest), where success is
    fetching the commanded fruit; None where no success of that kind is possible (no fruit
    commanded, a scenario that must end otherwise, or none in reach of any free pose).
    """
    driven = world.path_length_m
    expected = world.scenario.expect_target
    shortest = (shortest_reach_m(world, expected)
                if expected is not None and expected >= 0
                and world.scenario.expect_outcome is None else None)
    spl = None
    if shortest is not None:
        won = summary["outcome"] in ("fetched", "delivered") and bool(summary["target_reached"])
        to_reach = driven if driven_to_reach_m is None else driven_to_reach_m
        spl = round(won * shortest / max(to_reach, shortest, 1e-9), 4)
    reachable = (shortest is not None if expected is not None and expected >= 0
                 and world.scenario.expect_outcome is None else None)
    return {"path_length_m": round(driven, 3), "collisions": world.collisions,
            "shortest_path_m": None if shortest is None else round(shortest, 3), "spl": spl,
            "target_reachable": reachable}


DELIVERED_M = 0.4
"""A fruit this near the person's position (in the plane) at the end was delivered."""


def delivery_scores(world: World, summary: dict[str, Any], picked: int | None
                    ) -> dict[str, Any]:
    """``picked``, ``held_at_end``, ``delivered_object``, ``delivery_spl`` of a ``--deliver`` run.

    ``picked``: the fruit the cup held as the pick ended; ``held_at_end``: the one it holds at
    the end (a fruit picked, not delivered and not held at the end was dropped on the
    way). ``delivered_object``: the fruit
    within ``DELIVERED_M`` of the person at the end, held or put down (the nearest), or
    None. ``delivery_spl``: SPL of the whole trip, success being the commanded fruit
    delivered, the shortest trip the shortest way into reach of it plus the shortest way
    from there to within ``REACHED_M`` of the person; None where ``spl`` is.
    """
    px, py = world.scenario.person_xy
    gaps = {o.placed.index: math.dist((px, py), world.object_xyz(o.placed.index)[:2])
            for o in world.objects}
    near = [i for i, gap in gaps.items() if gap <= DELIVERED_M]
    delivered = min(near, key=gaps.__getitem__) if near else None
    expected, spl = world.scenario.expect_target, None
    if summary.get("shortest_path_m") is not None and expected is not None and expected >= 0:
        obj = world.objects[expected].placed
        back = _shortest_between_m(world, (obj.x_m, obj.y_m), (px, py))
        if back is not None:
            shortest = float(summary["shortest_path_m"]) + back
            won = summary["outcome"] == "delivered" and delivered == expected
            spl = round(won * shortest / max(world.path_length_m, shortest, 1e-9), 4)
    return {"picked": picked, "held_at_end": world.held_index(), "delivered_object": delivered,
            "delivery_spl": spl}


def _shortest_between_m(world: World, start_xy: tuple[float, float],
                        goal_xy: tuple[float, float]) -> float | None:
    """Shortest driveable way from the free cell nearest ``start_xy`` into reach of a goal."""
    res = SCORING_RESOLUTION_M
    free, gx, gy = world.free_cells(res)
    if not free.any():
        return None
    nearest = np.unravel_index(np.argmin(np.where(free, np.hypot(gx - start_xy[0],
                                                               gy - start_xy[1]), np.inf)),
                               free.shape)
    region = np.hypot(gx - goal_xy[0], gy - goal_xy[1]) <= REACHED_M
    start = (int(nearest[0]), int(nearest[1]))
    return shortest_to_region_m(free, res, start, region)
