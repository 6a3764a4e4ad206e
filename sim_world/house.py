"""The house: rooms, walls, doorways, furniture and the rooms' stored search points.

This is the paper's hard-coded dictionary of rooms, kept as data: a house is a TOML file
(:mod:`sim_world.house_file`), and the shipped one, ``sim_world/houses/default.toml``, is
10 m x 8 m with four rooms in a 2 x 2 grid::

    y=8 +-----------------+-----------------+
        |  bedroom        |  living room    |
        |                 D                 |
    y=4 +-------D---------+-------D---------+
        |  hall           |  kitchen        |
        |                 D                 |
    y=0 +-----------------+-----------------+
       x=0               x=5               x=10

(``D`` marks a doorway). Units are metres in the world frame (x east, y north, z up);
yaws are degrees in files and radians in code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Box2D:
    """An axis-aligned rectangle on the floor, in metres."""

    x_min_m: float
    y_min_m: float
    x_max_m: float
    y_max_m: float

    def contains(self, x_m: float, y_m: float, margin_m: float = 0.0) -> bool:
        """True if the point lies inside the rectangle shrunk by ``margin_m``."""
        return (
            self.x_min_m + margin_m <= x_m <= self.x_max_m - margin_m
            and self.y_min_m + margin_m <= y_m <= self.y_max_m - margin_m
        )

    def distance_m(self, x_m: float, y_m: float) -> float:
        """Euclidean distance from a point to the rectangle (0 inside)."""
        dx = max(self.x_min_m - x_m, 0.0, x_m - self.x_max_m)
        dy = max(self.y_min_m - y_m, 0.0, y_m - self.y_max_m)
        return math.hypot(dx, dy)

    @property
    def centre(self) -> tuple[float, float]:
        """Centre (x, y) in metres."""
        return ((self.x_min_m + self.x_max_m) / 2.0, (self.y_min_m + self.y_max_m) / 2.0)

    @property
    def size(self) -> tuple[float, float]:
        """Size (x, y) in metres."""
        return (self.x_max_m - self.x_min_m, self.y_max_m - self.y_min_m)


def box_at(x_m: float, y_m: float, size_x_m: float, size_y_m: float) -> Box2D:
    """A rectangle from its centre and size."""
    return Box2D(x_m - size_x_m / 2, y_m - size_y_m / 2, x_m + size_x_m / 2, y_m + size_y_m / 2)


@dataclass(frozen=True)
class Part:
    """One solid box of a piece of furniture.

    Attributes:
        footprint: Its rectangle on the floor.
        z_min_m: Height of its bottom face.
        z_max_m: Height of its top face.
        rgb: Colour, components in [0, 1].
    """

    footprint: Box2D
    z_min_m: float
    z_max_m: float
    rgb: tuple[float, float, float]


@dataclass(frozen=True)
class Furniture:
    """A static piece of furniture made of boxes.

    Attributes:
        name: Unique name, e.g. ``"kitchen table"``.
        kind: ``table``, ``sofa``, ``bed``, ``cupboard``, ``box`` or ``fridge``.
        room: Room it stands in.
        parts: Its boxes; the first part's footprint is the whole footprint.
    """

    name: str
    kind: str
    room: str
    parts: tuple[Part, ...]

    @property
    def footprint(self) -> Box2D:
        """The rectangle covered by all parts."""
        return Box2D(
            min(p.footprint.x_min_m for p in self.parts),
            min(p.footprint.y_min_m for p in self.parts),
            max(p.footprint.x_max_m for p in self.parts),
            max(p.footprint.y_max_m for p in self.parts),
        )

    @property
    def height_m(self) -> float:
        """Height of the highest face."""
        return max(p.z_max_m for p in self.parts)

    @property
    def is_support(self) -> bool:
        """True if fruit may be placed on it."""
        return self.kind == "table"


@dataclass(frozen=True)
class Room:
    """A room and its stored search points (the paper's room dictionary).

    Attributes:
        name: Canonical name.
        bounds: Inner extent (wall centre lines).
        goal_xy_m: Stored goal coordinate of Algorithm 1, clear of furniture.
        corners_xy_m: Four corner search points of Algorithm 2, clear of furniture,
            listed counter-clockwise from the south-west.
        aliases: Other names a person may use.
        floor_rgb: Floor colour.
    """

    name: str
    bounds: Box2D
    goal_xy_m: tuple[float, float]
    corners_xy_m: tuple[tuple[float, float], ...]
    aliases: tuple[str, ...] = ()
    floor_rgb: tuple[float, float, float] = (0.6, 0.6, 0.6)


@dataclass(frozen=True)
class Wall:
    """A straight wall segment, as a box."""

    footprint: Box2D


@dataclass(frozen=True)
class Doorway:
    """A gap in a wall between two rooms."""

    rooms: tuple[str, str]
    opening: Box2D

    @property
    def width_m(self) -> float:
        """Clear width of the opening."""
        return max(self.opening.size)


@dataclass(frozen=True)
class HouseLayout:
    """Everything static about a house.

    Attributes:
        name: Layout name; part of the cache key of maps built from it.
        extent: Outer extent of the house.
        rooms: The rooms.
        walls: Wall boxes (doorways are gaps between them).
        doorways: The openings, for checks and pictures.
        furniture: Static furniture.
        wall_height_m: Height of every wall.
        default_start: Robot start (x m, y m, yaw deg) when a scenario names none.
    """

    name: str
    extent: Box2D
    rooms: tuple[Room, ...]
    walls: tuple[Wall, ...]
    doorways: tuple[Doorway, ...] = ()
    furniture: tuple[Furniture, ...] = ()
    wall_height_m: float = 1.5
    default_start: tuple[float, float, float] = (1.0, 1.0, 90.0)
    _aliases: dict[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for room in self.rooms:
            for name in (room.name, *room.aliases):
                self._aliases[name.lower()] = room.name

    @property
    def room_aliases(self) -> dict[str, str]:
        """Every name a person may use for a room (lower case) -> its canonical name."""
        return dict(self._aliases)

    @property
    def room_names(self) -> tuple[str, ...]:
        """Canonical room names in layout order."""
        return tuple(room.name for room in self.rooms)

    def resolve_room(self, name: str) -> Room | None:
        """The room for a name or alias, any case and spacing; None if unknown."""
        canonical = self._aliases.get(" ".join(name.lower().split()))
        return None if canonical is None else self.room(canonical)

    def room(self, name: str) -> Room:
        """The room with this canonical name.

        Raises:
            KeyError: If there is no such room.
        """
        for room in self.rooms:
            if room.name == name:
                return room
        raise KeyError(f"no room {name!r}; rooms are {', '.join(self.room_names)}")

    def room_at(self, x_m: float, y_m: float) -> Room | None:
        """The room whose bounds contain the point, or None."""
        for room in self.rooms:
            if room.bounds.contains(x_m, y_m):
                return room
        return None

    def obstacle_clearance_m(self, x_m: float, y_m: float) -> float:
        """Distance from a point to the nearest wall or piece of furniture."""
        boxes = [w.footprint for w in self.walls] + [f.footprint for f in self.furniture]
        return min((b.distance_m(x_m, y_m) for b in boxes), default=math.inf)


WALL_THICKNESS_M = 0.1


def __getattr__(name: str) -> HouseLayout:
    """``DEFAULT_HOUSE``: the shipped house file, read on first use.

    Its reader needs the classes above, so it cannot be read while this module loads.
    """
    if name != "DEFAULT_HOUSE":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from sim_world.house_file import SHIPPED_HOUSE, load_house

    house = load_house(SHIPPED_HOUSE)
    globals()["DEFAULT_HOUSE"] = house
    return house
