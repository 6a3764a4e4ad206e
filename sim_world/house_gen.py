"""Plausible houses from a seed (``imagine house --seed N``): 4 to 6 rooms, furnished.

Two rows of rooms, each room 3 m to 6.5 m wide (drawn 3 m to 5.5 m, the narrower row then
widened to the house's width) and each row 3 m to 5 m deep; the bedroom,
living room, kitchen and hall always, a study or a dining room besides in some. Doors join
rooms side by side in a row and rooms across the two rows where they share 1.6 m or more of
wall: a random spanning tree of those, then each other pair with a chance. Each room gets the
furniture of its kind, against its walls (a living room's coffee table stands free), every
piece checked by the house reader as it is added and dropped after 30 tries that fail. The
result is a house file's tables; :func:`generate_house` checks them into a layout.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from sim_world.house import HouseLayout
from sim_world.house_file import HouseError, house_from_dict

EXTRA_ROOMS = ("study", "dining room")
EXTRA_FLOORS = {"study": [0.55, 0.5, 0.45], "dining room": [0.65, 0.55, 0.45]}
FURNITURE: dict[str, tuple[tuple[str, str, float, float, float, bool], ...]] = {
    # kind, name, length along the wall, depth, height, against a wall
    "kitchen": (("table", "kitchen table", 1.2, 0.8, 0.75, True),
                ("fridge", "fridge", 0.7, 0.7, 1.6, True),
                ("cupboard", "kitchen cupboard", 0.6, 0.5, 0.9, True)),
    "living room": (("sofa", "sofa", 2.0, 0.8, 0.85, True),
                    ("table", "coffee table", 1.0, 0.5, 0.45, False),
                    ("cupboard", "tv cabinet", 1.2, 0.4, 0.6, True)),
    "bedroom": (("bed", "bed", 2.0, 1.4, 0.5, True),
                ("cupboard", "wardrobe", 1.2, 0.6, 1.8, True),
                ("table", "bedroom table", 0.6, 0.5, 0.55, True)),
    "hall": (("table", "hall table", 1.0, 0.6, 0.5, True),
             ("cupboard", "hall cupboard", 1.0, 0.5, 0.9, True),
             ("box", "hall boxes", 0.45, 0.45, 0.4, True)),
    "study": (("table", "desk", 1.2, 0.6, 0.75, True),
              ("cupboard", "bookcase", 1.0, 0.35, 1.8, True)),
    "dining room": (("table", "dining table", 1.4, 0.9, 0.75, False),
                    ("cupboard", "sideboard", 1.2, 0.45, 0.9, True)),
}
TRIES = 30
NAME_PREFIX = "generated-"
"""A generated house's name: this and its seed."""


def generate_house(seed: int) -> HouseLayout:
    """The checked house of a seed (the same seed, the same house)."""
    return house_from_dict(generated_house_dict(seed), f"<house seed {seed}>")


def generated_house_dict(seed: int) -> dict[str, Any]:
    """A house file's tables for a seed."""
    if seed < 0:
        raise ValueError(f"house seed {seed}: give 0 or more")
    rng = np.random.default_rng([seed, 4711])
    while True:
        data = _rooms_and_doors(rng, seed)
        try:
            house_from_dict(data)
        except HouseError:
            continue  # rounding left a room under 3 m, or no door reaches one: draw again
        break
    data["furniture"] = []
    for room in data["rooms"]:
        for piece in FURNITURE[room["name"]]:
            for _ in range(TRIES):
                item = _place(rng, room["box"], *piece, room_name=room["name"])
                try:
                    house_from_dict({**data, "furniture": [*data["furniture"], item]})
                except HouseError:
                    continue
                data["furniture"].append(item)
                break
    return data


def _rooms_and_doors(rng: np.random.Generator, seed: int) -> dict[str, Any]:
    """Rooms in two rows and the doors that join them."""
    while True:
        count = int(rng.integers(4, 7))
        low = int(rng.integers(count // 2, count - count // 2 + 1))
        rows = [low, count - low]
        widths = [_split(rng, n) for n in rows]
        width = max(sum(w) for w in widths)
        # The narrower row's rooms widen to the house's width, each staying within bounds.
        widths = [[w * width / sum(ws) for w in ws] for ws in widths]
        if all(3.0 <= w <= 6.5 for ws in widths for w in ws):
            break
    depths = [round(float(rng.uniform(3.0, 5.0)), 1) for _ in rows]
    names = ["bedroom", "living room", "kitchen", "hall",
             *rng.choice(EXTRA_ROOMS, size=count - 4, replace=False).tolist()]
    rng.shuffle(names)
    rooms, grid = [], []
    y0 = 0.0
    k = 0
    for r, ws in enumerate(widths):
        x0 = 0.0
        row = []
        for i, w in enumerate(ws):
            x1 = round(width, 1) if i == len(ws) - 1 else round(x0 + w, 1)
            box = [round(x0, 1), round(y0, 1), x1, round(y0 + depths[r], 1)]
            room = {"name": names[k], "box": box}
            if names[k] in EXTRA_FLOORS:
                room["floor_rgb"] = EXTRA_FLOORS[names[k]]
            rooms.append(room)
            row.append(room)
            k += 1
            x0 = x1
        grid.append(row)
        y0 += depths[r]
    data: dict[str, Any] = {"name": f"{NAME_PREFIX}{seed}",
                            "size": [round(width, 1), round(sum(depths), 1)], "rooms": rooms}
    data["doors"] = _doors(rng, grid)
    return data


def _split(rng: np.random.Generator, n: int) -> list[float]:
    return [float(rng.uniform(3.0, 5.5)) for _ in range(n)]


def _doors(rng: np.random.Generator, grid: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """A random spanning tree of the rooms that may share a door, and some of the rest."""
    pairs = []
    for row in grid:
        pairs += [(a, b, "x") for a, b in itertools.pairwise(row)]
    for a in grid[0]:
        for b in grid[1]:
            lo, hi = max(a["box"][0], b["box"][0]), min(a["box"][2], b["box"][2])
            if hi - lo >= 1.6:
                pairs.append((a, b, "y"))
    order = rng.permutation(len(pairs))
    linked = {id(grid[0][0])}
    chosen: list[int] = []
    grew = True
    while grew:  # a room no pair reaches stays out: the house reader refuses it, and it is redrawn
        grew = False
        for i in order:
            a, b, _ = pairs[i]
            if (id(a) in linked) != (id(b) in linked):
                linked |= {id(a), id(b)}
                chosen.append(int(i))
                grew = True
    chosen += [int(i) for i in order if i not in chosen and rng.random() < 0.3]
    return [_door(rng, *pairs[i]) for i in sorted(chosen)]


def _door(rng: np.random.Generator, a: dict[str, Any], b: dict[str, Any], axis: str
          ) -> dict[str, Any]:
    width = round(float(rng.uniform(0.9, 1.2)), 2)
    if axis == "x":  # a wall along y at a's east side
        at, lo, hi = a["box"][2], a["box"][1], a["box"][3]
    else:
        at, lo, hi = a["box"][3], max(a["box"][0], b["box"][0]), min(a["box"][2], b["box"][2])
    margin = min(width / 2 + 0.35, (hi - lo) / 2)  # a short shared wall: the door in its middle
    along = round(float(rng.uniform(lo + margin, hi - margin)), 2)
    return {"rooms": [a["name"], b["name"]], "width": width,
            "at": [at, along] if axis == "x" else [along, at]}


def _place(rng: np.random.Generator, room: list[float], kind: str, name: str, length: float,
           depth: float, height: float, on_wall: bool, room_name: str) -> dict[str, Any]:
    """A piece's box in a room: against a random wall, or standing free near the middle."""
    x0, y0, x1, y1 = room
    inner = 0.05
    if not on_wall:
        cx = float(rng.uniform(x0 + 1.2, x1 - 1.2))
        cy = float(rng.uniform(y0 + 1.2, y1 - 1.2))
        sx, sy = (length, depth) if rng.random() < 0.5 else (depth, length)
    else:
        side = int(rng.integers(4))
        along = (x0, x1) if side in (0, 2) else (y0, y1)
        pos = float(rng.uniform(along[0] + inner + length / 2, along[1] - inner - length / 2))
        sx, sy = (length, depth) if side in (0, 2) else (depth, length)
        cx, cy = {0: (pos, y0 + inner + depth / 2), 1: (x1 - inner - depth / 2, pos),
                  2: (pos, y1 - inner - depth / 2), 3: (x0 + inner + depth / 2, pos)}[side]
    box = [cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2]
    return {"kind": kind, "name": name, "room": room_name,
            "box": [round(v, 3) for v in box], "height": height}


def describe(layout: HouseLayout) -> str:
    """One line per room: its name, size and furniture."""
    lines = [f"{layout.name}: {layout.extent.size[0]:g} m x {layout.extent.size[1]:g} m, "
             f"{len(layout.rooms)} rooms, {len(layout.doorways)} doors"]
    for room in layout.rooms:
        w, h = room.bounds.size
        pieces = ", ".join(f.name for f in layout.furniture if f.room == room.name) or "empty"
        lines.append(f"  {room.name}: {w:g} m x {h:g} m ({pieces})")
    return "\n".join(lines)
