"""The house: rooms, walls, doorways, furniture and the rooms' stored search points.

This is the paper's hard-coded dictionary of rooms, kept as data in one place. The
default house is 10 m x 8 m with four rooms in a 2 x 2 grid::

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


def _wall_x(x_m: float, y0_m: float, y1_m: float) -> Wall:
    """A wall along y at x, from y0 to y1 (centre line)."""
    h = WALL_THICKNESS_M / 2
    return Wall(Box2D(x_m - h, y0_m - h, x_m + h, y1_m + h))


def _wall_y(y_m: float, x0_m: float, x1_m: float) -> Wall:
    """A wall along x at y, from x0 to x1 (centre line)."""
    h = WALL_THICKNESS_M / 2
    return Wall(Box2D(x0_m - h, y_m - h, x1_m + h, y_m + h))


def _door_x(x_m: float, y0_m: float, y1_m: float, rooms: tuple[str, str]) -> Doorway:
    h = WALL_THICKNESS_M / 2
    return Doorway(rooms, Box2D(x_m - h, y0_m + h, x_m + h, y1_m - h))


def _door_y(y_m: float, x0_m: float, x1_m: float, rooms: tuple[str, str]) -> Doorway:
    h = WALL_THICKNESS_M / 2
    return Doorway(rooms, Box2D(x0_m + h, y_m - h, x1_m - h, y_m + h))


WOOD = (0.55, 0.38, 0.22)
DARK_WOOD = (0.36, 0.24, 0.14)
WHITE = (0.9, 0.9, 0.88)
CARDBOARD = (0.66, 0.52, 0.34)


def _table(name: str, room: str, x: float, y: float, sx: float, sy: float, h: float) -> Furniture:
    """A table: a top slab over a solid pedestal, so a low lidar sees it."""
    top = Part(box_at(x, y, sx, sy), h - 0.04, h, WOOD)
    body = Part(box_at(x, y, sx - 0.06, sy - 0.06), 0.0, h - 0.04, DARK_WOOD)
    return Furniture(name, "table", room, (top, body))


def _block(
    name: str,
    kind: str,
    room: str,
    x: float,
    y: float,
    sx: float,
    sy: float,
    h: float,
    rgb: tuple[float, float, float],
) -> Furniture:
    return Furniture(name, kind, room, (Part(box_at(x, y, sx, sy), 0.0, h, rgb),))


def _sofa(name: str, room: str, x: float, y: float) -> Furniture:
    """A 2 m sofa against a north wall: seat and back."""
    colour = (0.25, 0.35, 0.6)
    seat = Part(box_at(x, y - 0.1, 2.0, 0.6), 0.0, 0.45, colour)
    back = Part(box_at(x, y + 0.3, 2.0, 0.2), 0.0, 0.85, (0.2, 0.28, 0.5))
    return Furniture(name, "sofa", room, (seat, back))


def _default_house() -> HouseLayout:
    """The shipped house: hall, kitchen, bedroom and living room, 10 m by 8 m."""
    return HouseLayout(
        name="default-house-v1",
        extent=Box2D(0, 0, 10, 8),
        rooms=_default_rooms(),
        walls=_default_walls(),
        doorways=_default_doorways(),
        furniture=_default_furniture(),
    )


def _default_walls() -> tuple[Wall, ...]:
    """The default house's exterior walls and the two interior walls with their gaps."""
    return (
        # Exterior.
        _wall_y(0.0, 0.0, 10.0),
        _wall_y(8.0, 0.0, 10.0),
        _wall_x(0.0, 0.0, 8.0),
        _wall_x(10.0, 0.0, 8.0),
        # x = 5, doorways hall-kitchen y in [1.4, 2.6], bedroom-living y in [5.4, 6.6].
        _wall_x(5.0, 0.0, 1.4),
        _wall_x(5.0, 2.6, 5.4),
        _wall_x(5.0, 6.6, 8.0),
        # y = 4, doorways hall-bedroom x in [1.9, 3.1], kitchen-living x in [6.9, 8.1].
        _wall_y(4.0, 0.0, 1.9),
        _wall_y(4.0, 3.1, 6.9),
        _wall_y(4.0, 8.1, 10.0),
    )


def _default_doorways() -> tuple[Doorway, ...]:
    """The default house's four doorways, the gaps of its interior walls."""
    return (
        _door_x(5.0, 1.4, 2.6, ("hall", "kitchen")),
        _door_x(5.0, 5.4, 6.6, ("bedroom", "living room")),
        _door_y(4.0, 1.9, 3.1, ("hall", "bedroom")),
        _door_y(4.0, 6.9, 8.1, ("kitchen", "living room")),
    )


def _corners(b: Box2D, inset: float = 0.8) -> tuple[tuple[float, float], ...]:
    """A room's four search points, ``inset`` in from its corners."""
    return (
        (b.x_min_m + inset, b.y_min_m + inset),
        (b.x_max_m - inset, b.y_min_m + inset),
        (b.x_max_m - inset, b.y_max_m - inset),
        (b.x_min_m + inset, b.y_max_m - inset),
    )


def _default_rooms() -> tuple[Room, ...]:
    """The default house's four rooms, in layout order."""
    hall_b, kitchen_b = Box2D(0, 0, 5, 4), Box2D(5, 0, 10, 4)
    bedroom_b, living_b = Box2D(0, 4, 5, 8), Box2D(5, 4, 10, 8)
    return (
        Room("bedroom", bedroom_b, (3.2, 5.8), _corners(bedroom_b), (), (0.62, 0.55, 0.6)),
        Room("living room", living_b, (7.5, 5.2), _corners(living_b), ("lounge",),
             (0.6, 0.47, 0.33)),
        Room("kitchen", kitchen_b, (7.0, 2.0), _corners(kitchen_b), (), (0.75, 0.75, 0.72)),
        Room("hall", hall_b, (2.5, 2.0), _corners(hall_b), ("drawing room", "hallway"),
             (0.5, 0.5, 0.52)),
    )


def _default_furniture() -> tuple[Furniture, ...]:
    """The default house's furniture, room by room."""
    return (
        # Hall: table on the south wall, cupboard on the west wall, boxes.
        _table("hall table", "hall", 2.5, 0.45, 1.0, 0.6, 0.5),
        _block("hall cupboard", "cupboard", "hall", 0.35, 2.0, 0.5, 1.0, 0.9, WHITE),
        _block("hall boxes", "box", "hall", 1.5, 0.3, 0.45, 0.45, 0.4, CARDBOARD),
        # Kitchen: table on the east wall, fridge and a cupboard on the south wall.
        _table("kitchen table", "kitchen", 9.55, 2.0, 0.8, 1.2, 0.75),
        _block("fridge", "fridge", "kitchen", 7.5, 0.4, 0.7, 0.7, 1.6, (0.85, 0.87, 0.9)),
        _block("kitchen cupboard", "cupboard", "kitchen", 6.5, 0.3, 0.6, 0.5, 0.9,
               (0.7, 0.2, 0.15)),
        # Living room: sofa on the north wall, coffee table, TV cabinet on the east wall.
        _sofa("sofa", "living room", 7.5, 7.55),
        _table("coffee table", "living room", 7.5, 6.3, 1.0, 0.5, 0.45),
        _block("tv cabinet", "cupboard", "living room", 9.7, 6.0, 0.4, 1.2, 0.6, DARK_WOOD),
        # Bedroom: bed on the west wall, wardrobe and a small table on the north wall.
        _block("bed", "bed", "bedroom", 1.05, 6.0, 2.0, 1.4, 0.5, (0.8, 0.8, 0.9)),
        _block("wardrobe", "cupboard", "bedroom", 3.0, 7.65, 1.2, 0.6, 1.8, (0.45, 0.3, 0.2)),
        _table("bedroom table", "bedroom", 1.5, 7.7, 0.6, 0.5, 0.55),
    )


DEFAULT_HOUSE = _default_house()
