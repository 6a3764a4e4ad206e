"""Small layouts and scenarios for simulator tests."""

from __future__ import annotations

from typing import Any

from sim_world.house import Box2D, HouseLayout, Room, Wall
from sim_world.scenario import Scenario, scenario_from_dict

OPEN = Box2D(-20.0, -20.0, 20.0, 20.0)


def open_layout(walls: tuple[Wall, ...] = ()) -> HouseLayout:
    """One big room with no furniture and the given walls."""
    room = Room("field", OPEN, (0.0, 0.0), ((-1, -1), (1, -1), (1, 1), (-1, 1)))
    return HouseLayout("test-open", OPEN, (room,), walls, default_start=(0.0, 0.0, 0.0))


def open_scenario(
    objects: list[dict[str, Any]] | None = None,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    walls: tuple[Wall, ...] = (),
    seed: int = 1,
) -> Scenario:
    """A scenario in the open layout."""
    data: dict[str, Any] = {"seed": seed, "robot": {"start": list(start)},
                            "objects": [{"room": "field", **o} for o in objects or []]}
    return scenario_from_dict(data, "<test>", open_layout(walls))
