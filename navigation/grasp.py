"""The arm's moves for a pick and a hand-over, in the robot's base frame (metres).

A pick from above with a suction cup, as Ravens and OK-Robot's drop-in suction do it: from a
ready pose high over the front, straight over the fruit, then a guarded descent (the cup
goes down a step a tick until its contact switch closes, or to a floor below which the fruit
cannot be), then straight up. A hand-over puts the fruit down on the line to the person,
at the nearest point the arm reaches, lowered until the fruit clears the floor by a little.
Straight moves are cut into steps the arm's position motors follow closely, so the cup and
what it holds keep to the line. Plain functions, no simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Point = tuple[float, float, float]


@dataclass(frozen=True)
class GraspConfig:
    """Settings of the moves.

    Attributes:
        ready_m: The cup's face at the ready pose (high over the front, below the camera's
            view), where every pick and hand-over starts and ends.
        hover_m: Above the fruit's top (or, not knowing it, above ``tallest_m``) before the
            descent.
        tallest_m: No fruit stands taller than this above what it lies on.
        below_top_m: The descent gives up this far below the top it expected.
        floor_clear_m: ... and, not knowing the top, this far above what the fruit lies on.
        step_m: A straight move's step per tick.
        lift_m: Above the touch point after the seal.
        back_x_m: Lifted, the cup draws back at that height to this far ahead (clear of
            the camera above the base's front); it then carries the fruit at the ready pose.
        off_table_m: Before lowering a fruit lifted from a table, the robot backs this far
            away from it (the fruit would catch the table's edge).
        hand_over_m: The nearest and the furthest ahead the arm puts a fruit down (the
            nearest clear of the base's front with a banana held by its end).
        drop_m: The fruit's lowest point is let go this far above the floor.
    """

    ready_m: Point = (0.16, 0.0, 0.72)
    hover_m: float = 0.1
    tallest_m: float = 0.12
    below_top_m: float = 0.05
    floor_clear_m: float = 0.012
    step_m: float = 0.02
    lift_m: float = 0.15
    back_x_m: float = 0.26
    off_table_m: float = 0.15
    hand_over_m: tuple[float, float] = (0.38, 0.5)
    drop_m: float = 0.015


def straight(start: Point, end: Point, step_m: float) -> list[Point]:
    """Points from ``start`` (left out) to ``end`` (kept) at most ``step_m`` apart."""
    if step_m <= 0:
        raise ValueError(f"step_m {step_m}: must be > 0")
    n = max(1, math.ceil(math.dist(start, end) / step_m))
    return [(start[0] + (end[0] - start[0]) * i / n, start[1] + (end[1] - start[1]) * i / n,
             start[2] + (end[2] - start[2]) * i / n) for i in range(1, n + 1)]


def hover_point(x_m: float, y_m: float, top_m: float | None, below_m: float,
                config: GraspConfig) -> Point:
    """Where the descent starts: over the grasp point, clear of the fruit's top."""
    top = top_m if top_m is not None else below_m + config.tallest_m
    return x_m, y_m, top + config.hover_m


def lowest_m(top_m: float | None, below_m: float, config: GraspConfig) -> float:
    """How low the descent may go before it gives up (touched nothing)."""
    floor = below_m + config.floor_clear_m
    return floor if top_m is None else max(floor, top_m - config.below_top_m)


def hand_over_point(person_xy: tuple[float, float], held_height_m: float,
                    config: GraspConfig) -> Point:
    """Where the cup lets go: towards the person (base frame), as near them as the arm goes.

    The fruit hangs ``held_height_m`` below the cup; it is let go ``drop_m`` above the floor.
    """
    near, far = config.hand_over_m
    d = math.hypot(*person_xy)
    bearing = math.atan2(person_xy[1], person_xy[0]) if d > 1e-6 else 0.0
    reach = min(max(d, near), far)
    return (reach * math.cos(bearing), reach * math.sin(bearing),
            held_height_m + config.drop_m)
