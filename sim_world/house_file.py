"""Houses as TOML files (DESIGN.md, "Houses beyond the default"): read, check, write.

A house file gives the outer size, the rooms (boxes that tile the house), the doors (each on
the wall two rooms share) and the furniture; the walls follow from the rooms and the doors.
A room without a stored ``goal`` gets one computed from its free space, as do the four corner
search points of every room: the point of the room clear of walls and furniture by
``CLEAR_M`` nearest the room's centre, or nearest a point ``CORNER_INSET_M`` in from each
corner. Every problem is a :class:`HouseError` whose one line names the file and the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim_world.house import (
    WALL_THICKNESS_M,
    Box2D,
    Doorway,
    Furniture,
    HouseLayout,
    Part,
    Room,
    Wall,
)
from sim_world.toml_reader import TomlReader, read_toml

SHIPPED_HOUSE = Path(__file__).resolve().parent / "houses" / "default.toml"
KINDS = ("table", "sofa", "bed", "cupboard", "box", "fridge")
KIND_RGB = {"table": (0.55, 0.38, 0.22), "sofa": (0.25, 0.35, 0.6), "bed": (0.8, 0.8, 0.9),
            "cupboard": (0.9, 0.9, 0.88), "box": (0.66, 0.52, 0.34),
            "fridge": (0.85, 0.87, 0.9)}
"""Each kind's colour where the file gives none (a table's top; a sofa's seat)."""
TABLE_BODY_RGB = (0.36, 0.24, 0.14)
SOFA_BACK_RGB = (0.2, 0.28, 0.5)
SOFA_SEAT_M, SOFA_BACK_M, TABLE_TOP_M = 0.45, 0.2, 0.04
FLOOR_RGB = {"bedroom": (0.62, 0.55, 0.6), "living room": (0.6, 0.47, 0.33),
             "kitchen": (0.75, 0.75, 0.72), "hall": (0.5, 0.5, 0.52)}
REQUIRED_ROOMS = ("bedroom", "living room", "kitchen", "hall")
ROOM_COUNT = (4, 6)
ROOM_MIN_M = 3.0
DOOR_WIDTH_M = (0.7, 2.0)
CLEAR_M = 0.45
"""Computed stored points keep this far from walls and furniture (the robot's 0.2 m radius
and a margin the planner's inflation leaves it)."""
CORNER_INSET_M = 0.8
DOOR_CLEAR_M = 0.4
"""Furniture keeps this far from a doorway's opening, so the robot can pass."""
GRID_M = 0.05
_EPS = 1e-6
_TOP_KEYS = ("name", "size", "start", "wall_height", "rooms", "doors", "furniture")
_ROOM_KEYS = ("name", "aliases", "box", "goal", "floor_rgb")
_DOOR_KEYS = ("rooms", "at", "width")
_FURNITURE_KEYS = ("kind", "room", "box", "height", "name", "rgb")


class HouseError(ValueError):
    """A house file is malformed or inconsistent; the message is one line."""


class _Reader(TomlReader):
    def __init__(self, source: str) -> None:
        super().__init__(source, HouseError)

    def box(self, table: Mapping[str, Any], key: str, where: str) -> Box2D:
        if key not in table:
            self.fail(f"{where}.{key}", "is missing; give [x0, y0, x1, y1] in metres")
        x0, y0, x1, y1 = self.numbers(table[key], f"{where}.{key}", 4)
        if not (x0 < x1 and y0 < y1):
            self.fail(f"{where}.{key}", f"{[x0, y0, x1, y1]}: need x0 < x1 and y0 < y1")
        return Box2D(x0, y0, x1, y1)

    def rgb(self, table: Mapping[str, Any], key: str, where: str,
            default: tuple[float, float, float]) -> tuple[float, float, float]:
        if key not in table:
            return default
        r, g, b = self.numbers(table[key], f"{where}.{key}", 3)
        if not all(0.0 <= c <= 1.0 for c in (r, g, b)):
            self.fail(f"{where}.{key}", "components must lie in 0..1")
        return (r, g, b)


def load_house(path: str | Path) -> HouseLayout:
    """Read and check a house file.

    Raises:
        HouseError: On any problem, with a one-line message naming file and key.
    """
    file = Path(path)
    return house_from_dict(read_toml(file, HouseError, "house"), str(file))


def house_from_dict(data: Mapping[str, Any], source: str = "<house>") -> HouseLayout:
    """A checked house from a file's tables (see the module docstring)."""
    r = _Reader(source)
    r.keys(data, "", _TOP_KEYS)
    name = r.typed(data, "name", str)
    width, depth = r.numbers(r.typed(data, "size", list), "size", 2)
    if width <= 0 or depth <= 0:
        r.fail("size", f"{[width, depth]}: both must be above 0")
    extent = Box2D(0.0, 0.0, width, depth)
    rooms = _rooms(r, r.array(data, "rooms"), extent)
    doors = [_door(r, d, f"doors[{i}]", rooms) for i, d in enumerate(r.array(data, "doors"))]
    _check_connected(r, rooms, doors)
    walls, doorways = derive_walls(extent, [b for _, b, *_ in rooms], doors)
    furniture = tuple(_furniture(r, f, f"furniture[{i}]", rooms, doorways)
                      for i, f in enumerate(r.array(data, "furniture")))
    _check_overlaps(r, furniture)
    wall_height = r.number(data, "wall_height", default=1.5)
    if not 0.5 <= wall_height <= 5.0:
        r.fail("wall_height", f"{wall_height}: allowed 0.5..5")
    clearance = clearance_grid(extent, walls, furniture)
    built = []
    for i, (room_name, bounds, aliases, goal, floor_rgb) in enumerate(rooms):
        key = f"rooms[{i}]"
        if goal is not None and clearance.at(*goal) < 0.3:
            r.fail(f"{key}.goal", f"{list(goal)} is {clearance.at(*goal):.2f} m from a wall or "
                   "furniture; a stored goal needs 0.3 m")
        goal = goal or clearance.nearest_clear(bounds, bounds.centre, CLEAR_M)
        corners = tuple(clearance.nearest_clear(bounds, c, CLEAR_M) for c in _insets(bounds))
        if goal is None or any(c is None for c in corners):
            r.fail(key, f"the {room_name} has no spot {CLEAR_M} m clear of walls and furniture "
                   "for its stored points; move furniture out of it")
        built.append(Room(room_name, bounds, goal, corners, aliases, floor_rgb))  # type: ignore[arg-type]
    layout = HouseLayout(name=name, extent=extent, rooms=tuple(built), walls=walls,
                         doorways=doorways, furniture=furniture, wall_height_m=wall_height,
                         default_start=_start(r, data, built, clearance))
    _check_reachable(r, layout, clearance)
    return layout


def _rooms(r: _Reader, tables: list[Any], extent: Box2D
           ) -> list[tuple[str, Box2D, tuple[str, ...], tuple[float, float] | None,
                       tuple[float, float, float]]]:
    """The rooms' names, boxes, aliases, stored goals and floors, checked to tile the house."""
    if not ROOM_COUNT[0] <= len(tables) <= ROOM_COUNT[1]:
        r.fail("rooms", f"{len(tables)} rooms; a house has {ROOM_COUNT[0]} to {ROOM_COUNT[1]}")
    rooms = []
    names: set[str] = set()
    for i, t in enumerate(tables):
        key = f"rooms[{i}]"
        if not isinstance(t, dict):
            r.fail(key, "must be a table ([[rooms]])")
        r.keys(t, key + ".", _ROOM_KEYS)
        name = " ".join(r.typed(t, "name", str, prefix=key + ".").lower().split())
        aliases = r.typed(t, "aliases", list, default=[], prefix=key + ".")
        if not all(isinstance(a, str) and a.strip() for a in aliases):
            r.fail(f"{key}.aliases", "must be a list of names")
        for n in (name, *(a.lower() for a in aliases)):
            if n in names:
                r.fail(f"{key}.name", f"{n!r} names two rooms")
            names.add(n)
        box = r.box(t, "box", key)
        if not (extent.x_min_m - _EPS <= box.x_min_m and box.x_max_m <= extent.x_max_m + _EPS
                and extent.y_min_m - _EPS <= box.y_min_m and box.y_max_m <= extent.y_max_m + _EPS):
            r.fail(f"{key}.box", f"leaves the house's size {list(extent.size)}")
        if min(box.size) < ROOM_MIN_M - _EPS:
            r.fail(f"{key}.box", f"{box.size[0]:g} m x {box.size[1]:g} m; a room is at least "
                   f"{ROOM_MIN_M:g} m by {ROOM_MIN_M:g} m")
        goal = None
        if "goal" in t:
            gx, gy = r.numbers(t["goal"], f"{key}.goal", 2)
            if not box.contains(gx, gy):
                r.fail(f"{key}.goal", f"{[gx, gy]} is not inside the room's box")
            goal = (gx, gy)
        floor = r.rgb(t, "floor_rgb", key, FLOOR_RGB.get(name, (0.6, 0.6, 0.6)))
        rooms.append((name, box, tuple(aliases), goal, floor))
    for required in REQUIRED_ROOMS:
        if required not in {n for n, *_ in rooms}:
            r.fail("rooms", f"no {required}; a house has {', '.join(REQUIRED_ROOMS)}")
    for i, (_, a, *_) in enumerate(rooms):
        for j in range(i):
            b = rooms[j][1]
            if _overlap(a, b) > _EPS:
                r.fail(f"rooms[{i}].box", f"overlaps rooms[{j}] ({rooms[j][0]})")
    covered = sum(b.size[0] * b.size[1] for _, b, *_ in rooms)
    if abs(covered - extent.size[0] * extent.size[1]) > 1e-3:
        r.fail("rooms", f"cover {covered:g} of the house's {extent.size[0] * extent.size[1]:g} "
               "square metres; rooms must tile the house, with no gaps")
    return rooms


def _overlap(a: Box2D, b: Box2D) -> float:
    """Area two boxes share."""
    w = min(a.x_max_m, b.x_max_m) - max(a.x_min_m, b.x_min_m)
    h = min(a.y_max_m, b.y_max_m) - max(a.y_min_m, b.y_min_m)
    return max(w, 0.0) * max(h, 0.0)


def shared_wall(a: Box2D, b: Box2D) -> tuple[str, float, float, float] | None:
    """The wall two rooms share: (``x`` or ``y``, its coordinate, span start, span end)."""
    for axis, (a0, a1, b0, b1, s0, s1, t0, t1) in (
            ("x", (a.x_min_m, a.x_max_m, b.x_min_m, b.x_max_m,
                   a.y_min_m, a.y_max_m, b.y_min_m, b.y_max_m)),
            ("y", (a.y_min_m, a.y_max_m, b.y_min_m, b.y_max_m,
                   a.x_min_m, a.x_max_m, b.x_min_m, b.x_max_m))):
        at = a1 if abs(a1 - b0) < _EPS else a0 if abs(a0 - b1) < _EPS else None
        lo, hi = max(s0, t0), min(s1, t1)
        if at is not None and hi - lo > _EPS:
            return axis, at, lo, hi
    return None


DoorSpec = tuple[tuple[str, str], str, float, float, float]
"""A door: its rooms, the wall's axis (``x``: a wall along y at that x), the wall's coordinate,
the door's centre along the wall and its clear width."""


def _door(r: _Reader, t: Any, key: str, rooms: Sequence[tuple[Any, ...]]) -> DoorSpec:
    if not isinstance(t, dict):
        r.fail(key, "must be a table ([[doors]])")
    r.keys(t, key + ".", _DOOR_KEYS)
    pair = r.typed(t, "rooms", list, prefix=key + ".")
    boxes = {name: box for name, box, *_ in rooms}
    if len(pair) != 2 or not all(isinstance(n, str) for n in pair) or pair[0] == pair[1]:
        r.fail(f"{key}.rooms", f"{pair!r}: name two different rooms")
    names = tuple(" ".join(n.lower().split()) for n in pair)
    for n in names:
        if n not in boxes:
            r.fail(f"{key}.rooms", f"no room {n!r}; rooms are {', '.join(boxes)}")
    x, y = r.numbers(r.typed(t, "at", list, prefix=key + "."), f"{key}.at", 2)
    width = r.number(t, "width", default=1.0, prefix=key + ".")
    if not DOOR_WIDTH_M[0] <= width <= DOOR_WIDTH_M[1]:
        r.fail(f"{key}.width", f"{width:g}: allowed {DOOR_WIDTH_M[0]:g}..{DOOR_WIDTH_M[1]:g} m")
    wall = shared_wall(boxes[names[0]], boxes[names[1]])
    if wall is None:
        r.fail(f"{key}.rooms", f"the {names[0]} and the {names[1]} share no wall")
    axis, at, lo, hi = wall  # type: ignore[misc]
    across, along = (x, y) if axis == "x" else (y, x)
    half = width / 2 + WALL_THICKNESS_M
    if abs(across - at) > WALL_THICKNESS_M or along - half < lo - _EPS or along + half > hi + _EPS:
        r.fail(f"{key}.at", f"{[x, y]} with width {width:g} is not on the wall the {names[0]} "
               f"and the {names[1]} share ({axis} = {at:g}, from {lo:g} to {hi:g})")
    return (names[0], names[1]), axis, at, along, width


def _check_connected(r: _Reader, rooms: Sequence[tuple[Any, ...]],
                     doors: Sequence[DoorSpec]) -> None:
    reached = {rooms[0][0]}
    grew = True
    while grew:
        grew = False
        for (a, b), *_ in doors:
            if (a in reached) != (b in reached):
                reached |= {a, b}
                grew = True
    cut_off = [name for name, *_ in rooms if name not in reached]
    if cut_off:
        r.fail("doors", f"no door leads to the {', the '.join(cut_off)}")


def derive_walls(extent: Box2D, rooms: Sequence[Box2D], doors: Sequence[DoorSpec]
                 ) -> tuple[tuple[Wall, ...], tuple[Doorway, ...]]:
    """The wall boxes round and between the rooms, with the doors' gaps, and the openings."""
    h = WALL_THICKNESS_M / 2
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for b in rooms:
        for axis, at, lo, hi in (("y", b.y_min_m, b.x_min_m, b.x_max_m),
                                 ("y", b.y_max_m, b.x_min_m, b.x_max_m),
                                 ("x", b.x_min_m, b.y_min_m, b.y_max_m),
                                 ("x", b.x_max_m, b.y_min_m, b.y_max_m)):
            lines.setdefault((axis, round(at, 6)), []).append((lo, hi))
    walls, doorways = [], []
    for (axis, at), spans in sorted(lines.items()):
        gaps = sorted((c - w / 2 - h, c + w / 2 + h) for _, a, d, c, w in doors
                      if a == axis and abs(d - at) < _EPS)
        for lo, hi in _cut(_union(spans), gaps):
            walls.append(Wall(Box2D(at - h, lo - h, at + h, hi + h) if axis == "x"
                              else Box2D(lo - h, at - h, hi + h, at + h)))
    for pair, axis, at, c, w in doors:
        opening = (Box2D(at - h, c - w / 2, at + h, c + w / 2) if axis == "x"
                   else Box2D(c - w / 2, at - h, c + w / 2, at + h))
        doorways.append(Doorway(pair, opening))
    return tuple(walls), tuple(doorways)


def _union(spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(spans):
        if merged and lo <= merged[-1][1] + _EPS:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _cut(spans: list[tuple[float, float]], gaps: list[tuple[float, float]]
         ) -> list[tuple[float, float]]:
    """Centre-line spans less the doors' gaps.

    In centre-line terms: each wall box reaches half a wall's thickness past its span's end,
    so a gap is the door's width and a wall's thickness.
    """
    out = []
    for lo, hi in spans:
        start = lo
        for g0, g1 in gaps:
            if g0 >= start - _EPS and g1 <= hi + _EPS:
                out.append((start, g0))
                start = g1
        out.append((start, hi))
    return [(a, b) for a, b in out if b - a > _EPS]


def _furniture(r: _Reader, t: Any, key: str, rooms: Sequence[tuple[Any, ...]],
               doorways: Sequence[Doorway]) -> Furniture:
    if not isinstance(t, dict):
        r.fail(key, "must be a table ([[furniture]])")
    r.keys(t, key + ".", _FURNITURE_KEYS)
    kind = r.choice(t, "kind", KINDS, key)
    boxes = {name: box for name, box, *_ in rooms}
    room = " ".join(r.typed(t, "room", str, prefix=key + ".").lower().split())
    if room not in boxes:
        r.fail(f"{key}.room", f"no room {room!r}; rooms are {', '.join(boxes)}")
    box = r.box(t, "box", key)
    inner = boxes[room]
    h = WALL_THICKNESS_M / 2
    if not (inner.x_min_m + h - _EPS <= box.x_min_m and box.x_max_m <= inner.x_max_m - h + _EPS
            and inner.y_min_m + h - _EPS <= box.y_min_m
            and box.y_max_m <= inner.y_max_m - h + _EPS):
        r.fail(f"{key}.box", f"is not inside the {room} (its walls' inner faces)")
    height = r.number(t, "height", prefix=key + ".")
    if not 0.1 <= height <= 2.5:
        r.fail(f"{key}.height", f"{height:g}: allowed 0.1..2.5 m")
    for d in doorways:
        if _box_gap(box, d.opening) < DOOR_CLEAR_M:
            r.fail(f"{key}.box", f"stands across the door between the {d.rooms[0]} and the "
                   f"{d.rooms[1]}; keep {DOOR_CLEAR_M:g} m clear of it")
    name = r.typed(t, "name", str, default=f"{room} {kind}", prefix=key + ".")
    rgb = r.rgb(t, "rgb", key, KIND_RGB[kind])
    return Furniture(name, kind, room, _parts(kind, box, height, rgb, inner))


def _box_gap(a: Box2D, b: Box2D) -> float:
    dx = max(b.x_min_m - a.x_max_m, a.x_min_m - b.x_max_m, 0.0)
    dy = max(b.y_min_m - a.y_max_m, a.y_min_m - b.y_max_m, 0.0)
    return math.hypot(dx, dy)


def _parts(kind: str, box: Box2D, height: float, rgb: tuple[float, float, float],
           room: Box2D) -> tuple[Part, ...]:
    """A piece's boxes: a table's top over a pedestal, a sofa's seat and its back to the wall."""
    if kind == "table":
        d = 0.03
        body = Box2D(box.x_min_m + d, box.y_min_m + d, box.x_max_m - d, box.y_max_m - d)
        return (Part(box, height - TABLE_TOP_M, height, rgb),
                Part(body, 0.0, height - TABLE_TOP_M, TABLE_BODY_RGB))
    if kind == "sofa":
        # The back stands along the side nearest a wall of its room.
        gaps = {"n": room.y_max_m - box.y_max_m, "s": box.y_min_m - room.y_min_m,
                "e": room.x_max_m - box.x_max_m, "w": box.x_min_m - room.x_min_m}
        side = min(gaps, key=lambda k: gaps[k])
        t = SOFA_BACK_M
        back, seat = {
            "n": (Box2D(box.x_min_m, box.y_max_m - t, box.x_max_m, box.y_max_m),
                  Box2D(box.x_min_m, box.y_min_m, box.x_max_m, box.y_max_m - t)),
            "s": (Box2D(box.x_min_m, box.y_min_m, box.x_max_m, box.y_min_m + t),
                  Box2D(box.x_min_m, box.y_min_m + t, box.x_max_m, box.y_max_m)),
            "e": (Box2D(box.x_max_m - t, box.y_min_m, box.x_max_m, box.y_max_m),
                  Box2D(box.x_min_m, box.y_min_m, box.x_max_m - t, box.y_max_m)),
            "w": (Box2D(box.x_min_m, box.y_min_m, box.x_min_m + t, box.y_max_m),
                  Box2D(box.x_min_m + t, box.y_min_m, box.x_max_m, box.y_max_m)),
        }[side]
        return (Part(seat, 0.0, min(SOFA_SEAT_M, height), rgb),
                Part(back, 0.0, height, SOFA_BACK_RGB))
    return (Part(box, 0.0, height, rgb),)


def _check_overlaps(r: _Reader, furniture: Sequence[Furniture]) -> None:
    for i, a in enumerate(furniture):
        for j in range(i):
            if _overlap(a.footprint, furniture[j].footprint) > _EPS:
                r.fail(f"furniture[{i}].box", f"overlaps furniture[{j}] ({furniture[j].name})")


def _insets(b: Box2D) -> tuple[tuple[float, float], ...]:
    """The four points ``CORNER_INSET_M`` in from a room's corners, counter-clockwise from SW."""
    k = CORNER_INSET_M
    points = ((b.x_min_m + k, b.y_min_m + k), (b.x_max_m - k, b.y_min_m + k),
              (b.x_max_m - k, b.y_max_m - k), (b.x_min_m + k, b.y_max_m - k))
    return tuple((round(x, 6), round(y, 6)) for x, y in points)


class Clearance:
    """Distance from points of the house to the nearest wall or piece of furniture.

    Args:
        extent: The house's outer box.
        boxes: Every solid footprint (walls, furniture).
        resolution_m: Cell size of the grid the nearest-clear-point search uses.
    """

    def __init__(self, extent: Box2D, boxes: Sequence[Box2D], resolution_m: float = GRID_M
                 ) -> None:
        self.extent, self.boxes, self.resolution_m = extent, list(boxes), resolution_m
        cols = round(extent.size[0] / resolution_m)
        rows = round(extent.size[1] / resolution_m)
        gx, gy = np.meshgrid(extent.x_min_m + (np.arange(cols) + 0.5) * resolution_m,
                             extent.y_min_m + (np.arange(rows) + 0.5) * resolution_m)
        self.xs, self.ys = gx, gy
        self.distance = self._distances(gx, gy)

    def _distances(self, gx: NDArray[np.float64], gy: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        e = self.extent
        d = np.minimum.reduce([gx - e.x_min_m, e.x_max_m - gx, gy - e.y_min_m, e.y_max_m - gy])
        for b in self.boxes:
            dx = np.maximum(np.maximum(b.x_min_m - gx, gx - b.x_max_m), 0.0)
            dy = np.maximum(np.maximum(b.y_min_m - gy, gy - b.y_max_m), 0.0)
            d = np.minimum(d, np.hypot(dx, dy))
        return np.asarray(d)

    def reachable_from(self, xy: tuple[float, float], clear_m: float) -> NDArray[np.bool_]:
        """The grid points at least ``clear_m`` clear that connect to ``xy``'s (a flood fill)."""
        e, res = self.extent, self.resolution_m
        row = min(max(int((xy[1] - e.y_min_m) / res), 0), self.distance.shape[0] - 1)
        col = min(max(int((xy[0] - e.x_min_m) / res), 0), self.distance.shape[1] - 1)
        return reachable_cells(self.distance >= clear_m, (row, col))

    def at(self, x_m: float, y_m: float) -> float:
        """The clearance of one point."""
        return float(self._distances(np.array([x_m]), np.array([y_m]))[0])

    def nearest_clear(self, room: Box2D, xy: tuple[float, float], clear_m: float
                      ) -> tuple[float, float] | None:
        """``xy`` if it is ``clear_m`` clear, else the nearest grid point of the room that is."""
        if room.contains(*xy) and self.at(*xy) >= clear_m:
            return (round(xy[0], 6), round(xy[1], 6))
        ok = (self.distance >= clear_m) & (self.xs > room.x_min_m) & (self.xs < room.x_max_m) \
            & (self.ys > room.y_min_m) & (self.ys < room.y_max_m)
        if not ok.any():
            return None
        d = np.where(ok, np.hypot(self.xs - xy[0], self.ys - xy[1]), np.inf)
        k = np.unravel_index(int(np.argmin(d)), d.shape)
        return (round(float(self.xs[k]), 3), round(float(self.ys[k]), 3))


def clearance_grid(extent: Box2D, walls: Sequence[Wall], furniture: Sequence[Furniture],
                   resolution_m: float = GRID_M) -> Clearance:
    """The clearance of a house's walls and furniture."""
    return Clearance(extent, [w.footprint for w in walls] + [f.footprint for f in furniture],
                     resolution_m)


def _start(r: _Reader, data: Mapping[str, Any], rooms: Sequence[Room],
           clearance: Clearance) -> tuple[float, float, float]:
    if "start" not in data:
        hall = next(room for room in rooms if room.name == "hall")
        return (hall.goal_xy_m[0], hall.goal_xy_m[1], 0.0)
    x, y, yaw = r.numbers(data["start"], "start", 3)
    if clearance.at(x, y) < 0.3:
        r.fail("start", f"{[x, y]} is {clearance.at(x, y):.2f} m from a wall or furniture; the "
               "robot needs 0.3 m")
    return (x, y, yaw)


def _check_reachable(r: _Reader, layout: HouseLayout, clearance: Clearance) -> None:
    """Every room's stored points are reachable from the start, over the free space."""
    res = clearance.resolution_m
    reach = clearance.reachable_from(layout.default_start[:2], 0.25)
    for i, room in enumerate(layout.rooms):
        for x, y in (room.goal_xy_m, *room.corners_xy_m):
            if not reach[int(y / res), int(x / res)]:
                r.fail(f"rooms[{i}]", f"({x:g}, {y:g}) in the {room.name} cannot be reached "
                       "from the start; move furniture that closes the way")


def reachable_cells(free: NDArray[np.bool_], start: tuple[int, int]) -> NDArray[np.bool_]:
    """The free cells 4-connected to ``start`` (none if it is not free): a flood fill."""
    reach = np.zeros_like(free)
    if not free[start]:
        return reach
    reach[start] = True
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if (grown == reach).all():
            return reach
        reach = grown


def house_to_toml(layout: HouseLayout) -> str:
    """A house file for a layout (:func:`load_house` of it gives the same house)."""
    out = [f"name = {_q(layout.name)}", f"size = {_nums(layout.extent.size)}",
           f"start = {_nums(layout.default_start)}", f"wall_height = {layout.wall_height_m:g}"]
    for room in layout.rooms:
        b = room.bounds
        out += ["", "[[rooms]]", f"name = {_q(room.name)}"]
        if room.aliases:
            out.append(f"aliases = [{', '.join(_q(a) for a in room.aliases)}]")
        out += [f"box = {_nums((b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m))}",
                f"goal = {_nums(room.goal_xy_m)}", f"floor_rgb = {_nums(room.floor_rgb)}"]
    for d in layout.doorways:
        o = d.opening
        out += ["", "[[doors]]", f"rooms = [{_q(d.rooms[0])}, {_q(d.rooms[1])}]",
                f"at = {_nums(o.centre)}", f"width = {d.width_m:.10g}"]
    for f in layout.furniture:
        b = f.footprint
        corners = (b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m)
        out += ["", "[[furniture]]", f"kind = {_q(f.kind)}", f"name = {_q(f.name)}",
                f"room = {_q(f.room)}", f"box = {_nums(corners)}",
                f"height = {f.height_m:.10g}", f"rgb = {_nums(f.parts[0].rgb)}"]
    return "\n".join(out) + "\n"


def write_house(layout: HouseLayout, path: str | Path) -> Path:
    """Write a house file; returns its path."""
    file = Path(path)
    file.write_text(house_to_toml(layout), encoding="utf-8")
    return file


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _nums(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{float(v):.10g}" for v in values) + "]"
