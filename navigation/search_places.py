"""Where the search looks: the places of Algorithm 2's tour, as a queue.

The search turns where the robot stands, then at each of the room's corners in tour order
(nearest first from the room's stored goal, then nearest next); a turn whose best box was
not seen again leaves a sighting, which is visited next from ``look_m`` short of it. Places
are plain data for the tree's queue on the blackboard. Metres.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

XY = tuple[float, float]


class PlaceKind(enum.Enum):
    """Why the search goes to a place."""

    HERE = "here"
    SIGHTING = "sighting"
    LEAD = "lead"
    CORNER = "corner"


@dataclass(frozen=True)
class SearchPlace:
    """One place to turn at.

    Attributes:
        kind: Where the robot stands, a sighting's look-out or a corner.
        xy_m: The goal to drive to (None: turn where the robot is).
        radius_m: Radius of the disc the drive's goal is sampled from (Algorithm 1).
        label: A short name for messages and snapshots ("corner 2").
    """

    kind: PlaceKind
    xy_m: XY | None
    radius_m: float
    label: str


CORNER_RADIUS_M = 0.2
SIGHTING_RADIUS_M = 0.3
LOOK_CLOSER_M = 1.0
"""How far short of a sighting its look-out lies, on the line from the robot to it: near
enough that a fruit too small to be proposed from afar is a dozen pixels across, far enough
that it is still in view when the robot faces it."""
LEAD_RADIUS_M = 0.8
"""A lead's drive ends within this of it: near enough to see the fruit from the side the
obstacle does not hide, as free space allows."""
REJECT_RADIUS_M = 0.4
"""A box within this of a place where an approach lost its match is not taken again (the
localisation's and the laser's errors together stay well under it)."""


def tour_order(corners: Iterable[XY], start: XY) -> list[XY]:
    """Corners as a tour: nearest first from ``start``, then nearest next."""
    left = list(corners)
    here = start
    tour = []
    while left:
        nxt = min(left, key=lambda c: math.dist(c, here))
        left.remove(nxt)
        tour.append(nxt)
        here = nxt
    return tour


def search_places(corners: Iterable[XY], room_goal: XY, lead: XY | None = None
                  ) -> list[SearchPlace]:
    """The search's queue: a lead, then here, then the corners in tour order from the goal.

    A lead is where an approach saw its object beyond what stopped it (a fruit on the floor
    behind a table): the search goes round to it first, to a free pose within
    ``LEAD_RADIUS_M`` of it.
    """
    here = SearchPlace(PlaceKind.HERE, None, 0.0, "here")
    first = ([] if lead is None else
             [SearchPlace(PlaceKind.LEAD, lead, LEAD_RADIUS_M, f"lead ({lead[0]:.2f}, "
                          f"{lead[1]:.2f})")])
    return [*first, here, *(SearchPlace(PlaceKind.CORNER, c, CORNER_RADIUS_M, f"corner {k + 1}")
                            for k, c in enumerate(tour_order(corners, room_goal)))]


def near_any(point: XY | None, places: Sequence[XY], radius_m: float = REJECT_RADIUS_M
             ) -> bool:
    """Whether ``point`` lies within ``radius_m`` of any of ``places`` (False for None)."""
    return point is not None and any(math.dist(point, p) < radius_m for p in places)


def look_out(robot_xy: XY, sighting_xy: XY, look_m: float = LOOK_CLOSER_M) -> SearchPlace:
    """The place ``look_m`` short of a sighting on the line from the robot (at it if nearer)."""
    x, y = robot_xy
    sx, sy = sighting_xy
    d = math.hypot(sx - x, sy - y)
    share = max(0.0, d - look_m) / d if d > 0 else 0.0
    goal = (x + share * (sx - x), y + share * (sy - y))
    return SearchPlace(PlaceKind.SIGHTING, goal, SIGHTING_RADIUS_M,
                       f"sighting ({sx:.2f}, {sy:.2f})")
