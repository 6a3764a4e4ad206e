"""Scenarios: TOML files that say what is where, what the person asks for, and what to expect.

Format (see shared/DESIGN.md)::

    name = "kitchen-orange"
    seed = 7                                   # one seed drives every random choice
    house = "flat.toml"                        # optional: a house file (sim_world.house_file),
                                               # relative to this file; default: the shipped one
    [robot]
    start = [1.0, 1.0, 90.0]                   # x m, y m, yaw degrees; optional
    [[objects]]
    kind = "orange"                            # apple | orange | banana
    variant = "greenish"
    room = "kitchen"
    position = [6.2, 3.1]                      # optional; else placed at random in the room
    support = "floor"                          # floor | table
    yaw = 30.0                                 # optional, degrees; else random
    [command]
    text = "bring me an orange with a greenish tinge from the kitchen"   # or: audio = "cmd.wav"
    [expect]
    target = 0                                 # index into objects, or "none"
    outcome = "failed"                         # optional: the right outcome, if not the
    reason = "sensor fault"                    # target's; and words its reason contains
    [lighting]
    randomise = true                           # optional
    [[obstacles]]                              # things the map does not have
    size = [1.0, 0.3, 0.6]                     # box, x y z metres
    position = [7.5, 4.0]                      # centre; yaw = degrees, optional
    [[faults]]                                 # at simulated seconds after the start
    kind = "scan_dropout"                      # see FAULT_KEYS
    at_s = 20.0
    duration_s = 5.0
    rate = 1.0

Every problem is a :class:`ScenarioError` whose one-line message names the file, the key
and what is allowed.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sim_world.fruit import VARIANTS, nominal_footprint_radius_m
from sim_world.house import DEFAULT_HOUSE, Furniture, HouseLayout, Room
from sim_world.house_file import clearance_grid
from sim_world.toml_reader import TomlReader, read_toml

ROBOT_RADIUS_M = 0.2
OUTCOMES = ("fetched", "delivered", "not_found", "out_of_reach", "failed")
SUPPORTS = ("floor", "table")
_WALL_MARGIN_M = 0.12  # fruit centre to wall centre line, at least
_STOP_CLEARANCE_M = (1.0, 0.6, 1.2)
"""A randomly placed floor fruit keeps this far from the room's stored goal, its corner search
points and the doorways' centres (m). The robot stops at those points and drives through the
doorways; a fruit there would be driven round once the laser marks it, but the suites keep
their fruit where the search looks, not where it drives. A position given in the file is taken
as given."""
_FLOOR_REACH_M = 0.4
"""A randomly placed floor fruit lies this near a pose the robot can drive to from its start."""
_REACH_GRID_M = 0.05
PERSON_CLEARANCE_M = 0.15
"""A person stands at least this far from walls and furniture (half a person's width)."""
_TOP_KEYS = ("name", "seed", "house", "robot", "person", "objects", "command", "expect",
             "lighting", "obstacles", "faults")
_OBJECT_KEYS = ("kind", "variant", "room", "position", "support", "yaw")
_OBSTACLE_KEYS = ("size", "position", "yaw")
_MAX_OBSTACLE_M = 5.0
FAULT_KEYS: dict[str, tuple[str, ...]] = {
    "kidnap": ("dx_m", "dy_m", "dyaw_deg"),
    "bump": ("dx_m", "dy_m", "dyaw_deg"),
    "camera_dropout": ("duration_s", "rate"),
    "scan_dropout": ("duration_s", "rate"),
    "wheel_slip": ("duration_s", "factor"),
    "move_object": ("object", "position"),
}
"""Each fault kind and the keys it takes besides ``kind`` and ``at_s`` (shared/DESIGN.md)."""


class ScenarioError(ValueError):
    """A scenario file is malformed or inconsistent; the message is one line."""


@dataclass(frozen=True)
class ObstacleSpec:
    """A box the robot's map does not have (ground truth; the world builds it).

    Attributes:
        size_m: (x, y, z) extent in metres.
        x_m, y_m: Its centre on the floor.
        yaw_deg: Its heading.
    """

    size_m: tuple[float, float, float]
    x_m: float
    y_m: float
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class FaultSpec:
    """Something the world does to the robot or a fruit at a simulated time.

    Attributes:
        kind: A key of :data:`FAULT_KEYS`.
        at_s: Simulated seconds after the start when it fires.
        dx_m, dy_m, dyaw_deg: kidnap, bump: the robot's displacement in the world frame
            (the odometry is not told).
        duration_s: camera_dropout, scan_dropout, wheel_slip: how long it lasts.
        rate: camera_dropout, scan_dropout: the share of frames or beams lost (lost beams
            read NaN).
        factor: wheel_slip: the base moves at factor x commanded, the encoders report the
            command.
        object: move_object: the index of the fruit moved.
        position: move_object: where it is put, on the floor.
    """

    kind: str
    at_s: float
    dx_m: float = 0.0
    dy_m: float = 0.0
    dyaw_deg: float = 0.0
    duration_s: float = 0.0
    rate: float = 1.0
    factor: float = 1.0
    object: int | None = None
    position: tuple[float, float] | None = None

    def active(self, time_s: float) -> bool:
        """Whether a lasting fault is in force at ``time_s``."""
        return self.at_s <= time_s < self.at_s + self.duration_s


@dataclass(frozen=True)
class ObjectSpec:
    """A fruit as the scenario file states it (position may be left to the seed)."""

    kind: str
    variant: str
    room: str
    support: str = "floor"
    position_xy_m: tuple[float, float] | None = None
    yaw_deg: float | None = None


@dataclass(frozen=True)
class PlacedObject:
    """A fruit with its resolved pose: ground truth, for the world and for scoring.

    Attributes:
        index: Index into the scenario's objects.
        kind: apple, orange or banana.
        variant: Its variant.
        room: Canonical room name.
        support: ``floor`` or ``table``.
        support_name: The furniture it stands on, or None on the floor.
        x_m: Centre x in the world frame.
        y_m: Centre y in the world frame.
        base_z_m: Height of the surface it rests on.
        yaw_rad: Heading about z.
        instance_seed: Seed of its mesh and texture jitter.
    """

    index: int
    kind: str
    variant: str
    room: str
    support: str
    support_name: str | None
    x_m: float
    y_m: float
    base_z_m: float
    yaw_rad: float
    instance_seed: int


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        name: Scenario name.
        seed: The one seed behind every random choice of a run.
        robot_start: (x m, y m, yaw deg).
        person_xy: Where the person stands, to bring the fruit to (default: the start).
        objects: The fruit as written.
        placed: The fruit with resolved poses (same order).
        command_text: What the person says, if given as text.
        command_audio: A WAV file of the command, if given as audio.
        expect_target: Index of the commanded object, None if it is absent, or -1 when
            the file says nothing.
        expect_outcome: The right outcome where it is not the target's (``failed`` when a
            fault must end the mission), else None.
        expect_reason: Words the right outcome's reason contains (with ``expect_outcome``).
        randomise_lighting: Randomise lighting and furniture colours from the seed.
        source: Where it was read from (for messages).
        layout: The house.
        obstacles: Boxes the map does not have.
        faults: What the world does during the run, in the file's order.
    """

    name: str
    seed: int
    robot_start: tuple[float, float, float]
    objects: tuple[ObjectSpec, ...]
    placed: tuple[PlacedObject, ...]
    person_xy: tuple[float, float] = (0.0, 0.0)
    command_text: str | None = None
    command_audio: Path | None = None
    expect_target: int | None = -1
    expect_outcome: str | None = None
    expect_reason: str | None = None
    randomise_lighting: bool = False
    source: str = "<scenario>"
    layout: HouseLayout = DEFAULT_HOUSE
    obstacles: tuple[ObstacleSpec, ...] = ()
    faults: tuple[FaultSpec, ...] = ()

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario under another seed (random placements are redrawn)."""
        return _build(dataclasses.replace(self, seed=seed, placed=()))

    def with_command(self, text: str) -> Scenario:
        """The same scenario with another spoken command."""
        return dataclasses.replace(self, command_text=text, command_audio=None)


DEFAULT_SCENARIO = "default.toml"


def default_scenario_path() -> Path:
    """The default scenario shipped inside the package."""
    return Path(str(resources.files("sim_world") / "scenarios" / DEFAULT_SCENARIO))


def load_scenario(path: str | Path | None = None, layout: HouseLayout = DEFAULT_HOUSE,
                  house: HouseLayout | None = None) -> Scenario:
    """Read and validate a scenario file (the shipped default when ``path`` is None).

    Args:
        path: A TOML file, or None for the default scenario.
        layout: The house it plays in, unless the file names one.
        house: Play it in this house instead, whatever the file says: what is tied to
            the file's own house goes (objects' positions, the robot's start, obstacles,
            moved objects), and the objects are placed at random in their rooms.

    Returns:
        The validated scenario with resolved object poses.

    Raises:
        ScenarioError: On any problem, with a one-line message naming file and key.
    """
    file = Path(path) if path is not None else default_scenario_path()
    data = read_toml(file, ScenarioError, "scenario")
    if house is not None:
        data, layout = rehoused(data), house
    return scenario_from_dict(data, str(file), layout, base_dir=file.parent)


def rehoused(data: Mapping[str, Any]) -> dict[str, Any]:
    """A scenario's tables less what ties them to one house (see :func:`load_scenario`)."""
    out = {k: v for k, v in data.items() if k not in ("house", "robot", "person", "obstacles")}
    if isinstance(data.get("objects"), list):
        out["objects"] = [{k: v for k, v in o.items() if k != "position"}
                          if isinstance(o, dict) else o for o in data["objects"]]
    if isinstance(data.get("faults"), list):
        out["faults"] = [f for f in data["faults"]
                         if not (isinstance(f, dict) and f.get("kind") == "move_object")]
    return out


def scenario_from_dict(
    data: Mapping[str, Any],
    source: str = "<scenario>",
    layout: HouseLayout = DEFAULT_HOUSE,
    base_dir: Path | None = None,
) -> Scenario:
    """Validate a parsed scenario table.

    Args:
        data: The parsed TOML.
        source: Name used in messages.
        layout: The house, unless the scenario names its own (``house``).
        base_dir: Folder that relative audio and house paths are resolved against.

    Returns:
        The validated scenario.

    Raises:
        ScenarioError: On any problem.
    """
    r = _Reader(source)
    r.keys(data, "", _TOP_KEYS)
    layout = _house(r, data, base_dir) if "house" in data else layout
    name = r.typed(data, "name", str, default=Path(source).stem)
    seed = _seed(r, data)
    start = _robot_start(r, data, layout)
    objects = tuple(
        _object_spec(r, obj, f"objects[{i}]", layout)
        for i, obj in enumerate(r.array(data, "objects"))
    )
    text, audio = _command(r, data, base_dir)
    target, expect_outcome, expect_reason = _expectations(r, data, len(objects))
    lighting = r.table(data, "lighting", ("randomise",))
    randomise = r.typed(lighting, "randomise", bool, default=False, prefix="lighting.")
    obstacles = tuple(_obstacle(r, obs, f"obstacles[{i}]", layout)
                      for i, obs in enumerate(r.array(data, "obstacles")))
    faults = tuple(_fault(r, f, f"faults[{i}]", layout, len(objects))
                   for i, f in enumerate(r.array(data, "faults")))
    scenario = Scenario(
        name=name,
        seed=seed,
        robot_start=(float(start[0]), float(start[1]), float(start[2])),
        person_xy=_person(r, data, layout, start),
        objects=objects,
        placed=(),
        command_text=text,
        command_audio=audio,
        expect_target=target,
        expect_outcome=expect_outcome,
        expect_reason=expect_reason,
        randomise_lighting=randomise,
        source=source,
        layout=layout,
        obstacles=obstacles,
        faults=faults,
    )
    return _build(scenario)


def _house(r: _Reader, data: Mapping[str, Any], base_dir: Path | None) -> HouseLayout:
    """The house file the scenario names (relative to the scenario's folder)."""
    from sim_world.house_file import HouseError, load_house

    path = Path(r.typed(data, "house", str))
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    try:
        return load_house(path)
    except HouseError as e:
        return r.fail("house", str(e))


def _obstacle(r: _Reader, obs: Any, key: str, layout: HouseLayout) -> ObstacleSpec:
    """One ``[[obstacles]]`` table: a box inside the outer walls."""
    if not isinstance(obs, dict):
        r.fail(key, "must be a table ([[obstacles]])")
    r.keys(obs, key + ".", _OBSTACLE_KEYS)
    if "size" not in obs or "position" not in obs:
        r.fail(key, "needs size = [x, y, z] and position = [x, y] (metres)")
    size = r.numbers(obs["size"], f"{key}.size", 3)
    if not all(0 < v <= _MAX_OBSTACLE_M for v in size):
        r.fail(f"{key}.size", f"is {size}; each side must be above 0 and at most "
               f"{_MAX_OBSTACLE_M} m")
    x, y = r.numbers(obs["position"], f"{key}.position", 2)
    if not layout.extent.contains(x, y):
        e = layout.extent
        r.fail(f"{key}.position", f"({x}, {y}) is outside the house (x {e.x_min_m}..{e.x_max_m}, "
               f"y {e.y_min_m}..{e.y_max_m} m)")
    yaw = r.numbers([obs["yaw"]], f"{key}.yaw", 1)[0] if "yaw" in obs else 0.0
    return ObstacleSpec((size[0], size[1], size[2]), x, y, yaw)


def _fault(r: _Reader, fault: Any, key: str, layout: HouseLayout, objects: int) -> FaultSpec:
    """One ``[[faults]]`` table, checked against what its kind takes."""
    if not isinstance(fault, dict):
        r.fail(key, "must be a table ([[faults]])")
    kind = r.choice(fault, "kind", tuple(FAULT_KEYS), key)
    r.keys(fault, key + ".", ("kind", "at_s", *FAULT_KEYS[kind]))
    if "at_s" not in fault:
        r.fail(f"{key}.at_s", "is missing; give the simulated seconds when it fires")
    at_s = r.numbers([fault["at_s"]], f"{key}.at_s", 1)[0]
    if at_s < 0:
        r.fail(f"{key}.at_s", f"is {at_s}; give simulated seconds, 0 or more")

    def number(name: str, default: float, low: float, high: float) -> float:
        value = r.numbers([fault.get(name, default)], f"{key}.{name}", 1)[0]
        if not low <= value <= high:
            r.fail(f"{key}.{name}", f"is {value}; allowed {low:g}..{high:g}")
        return value

    if kind in ("kidnap", "bump"):
        return FaultSpec(kind, at_s, dx_m=number("dx_m", 0.0, -30, 30),
                         dy_m=number("dy_m", 0.0, -30, 30),
                         dyaw_deg=number("dyaw_deg", 0.0, -360, 360))
    if kind in ("camera_dropout", "scan_dropout"):
        return FaultSpec(kind, at_s, duration_s=number("duration_s", 5.0, 0.1, 3600),
                         rate=number("rate", 1.0, 0.01, 1.0))
    if kind == "wheel_slip":
        return FaultSpec(kind, at_s, duration_s=number("duration_s", 5.0, 0.1, 3600),
                         factor=number("factor", 0.5, 0.05, 2.0))
    index = fault.get("object")
    if not (isinstance(index, int) and not isinstance(index, bool) and 0 <= index < objects):
        r.fail(f"{key}.object", f"is {index!r}; allowed: an index 0..{objects - 1} into objects")
    if "position" not in fault:
        r.fail(f"{key}.position", "is missing; give [x, y] on the floor")
    x, y = r.numbers(fault["position"], f"{key}.position", 2)
    if not layout.extent.contains(x, y) or layout.obstacle_clearance_m(x, y) < 0.05:
        r.fail(f"{key}.position", f"({x}, {y}) is not free floor inside the house")
    return FaultSpec(kind, at_s, object=index, position=(x, y))


def _robot_start(r: _Reader, data: Mapping[str, Any], layout: HouseLayout
                 ) -> tuple[float, float, float]:
    """The ``[robot]`` table's start pose, or the house's default one."""
    robot = r.table(data, "robot", ("start",))
    start = layout.default_start
    if "start" in robot:
        start = tuple(r.numbers(robot["start"], "robot.start", 3))  # type: ignore[assignment]
    return start


def _person(r: _Reader, data: Mapping[str, Any], layout: HouseLayout,
            start: tuple[float, ...]) -> tuple[float, float]:
    """The ``[person]`` table's position (inside the outer walls), or the robot's start."""
    person = r.table(data, "person", ("position",))
    if "position" not in person:
        return float(start[0]), float(start[1])
    x, y = r.numbers(person["position"], "person.position", 2)
    if not layout.extent.contains(x, y, margin_m=0.0):
        r.fail("person.position", f"[{x:g}, {y:g}] is outside the house's outer walls")
    if layout.obstacle_clearance_m(x, y) < PERSON_CLEARANCE_M:
        r.fail("person.position", f"[{x:g}, {y:g}] is in or against a wall or furniture; a "
               f"person stands on free floor, {PERSON_CLEARANCE_M:g} m or more from them")
    return float(x), float(y)


def _expectations(r: _Reader, data: Mapping[str, Any], objects: int
                  ) -> tuple[int | None, str | None, str | None]:
    """The ``[expect]`` table: the target, the right outcome where not the target's, why."""
    target = _expected_target(r, data, objects)
    expect = r.table(data, "expect", ("target", "outcome", "reason"))
    outcome = r.choice(expect, "outcome", OUTCOMES, "expect") if "outcome" in expect else None
    return target, outcome, r.typed(expect, "reason", str, default=None, prefix="expect.")


def _command(r: _Reader, data: Mapping[str, Any], base_dir: Path | None
             ) -> tuple[str | None, Path | None]:
    """The ``[command]`` table: (text, audio file), at most one of them given."""
    command = r.table(data, "command", ("text", "audio"))
    text = r.typed(command, "text", str, default=None, prefix="command.")
    audio_s = r.typed(command, "audio", str, default=None, prefix="command.")
    if text is not None and audio_s is not None:
        r.fail("command", "give text or audio, not both")
    if text is not None and not text.strip():
        r.fail("command.text", "is empty; say what to fetch, e.g. 'get me an apple from the hall'")
    audio = None
    if audio_s is not None:
        audio = Path(audio_s) if base_dir is None else (base_dir / audio_s)
    return text, audio


def _expected_target(r: _Reader, data: Mapping[str, Any], objects: int) -> int | None:
    """The ``[expect]`` table's target: an object index, None (absent), or -1 (not said)."""
    expect = r.table(data, "expect", ("target", "outcome", "reason"))
    target: int | None = -1
    if "target" in expect:
        raw = expect["target"]
        if raw == "none":
            target = None
        elif isinstance(raw, int) and not isinstance(raw, bool) and 0 <= raw < objects:
            target = raw
        else:
            r.fail("expect.target", f"is {raw!r}; allowed: an index 0..{objects - 1} "
                   "into objects, or \"none\"")
    return target


def _seed(r: _Reader, data: Mapping[str, Any]) -> int:
    """The file's seed: an integer, 0 or more (default 0)."""
    seed: int = r.typed(data, "seed", int, default=0)
    if seed < 0:
        r.fail("seed", f"is {seed}; allowed: 0 or more")
    return seed


def _build(scenario: Scenario) -> Scenario:
    """Check the robot start and resolve every object's pose from the seed."""
    r = _Reader(scenario.source)
    layout = scenario.layout
    x, y, _ = scenario.robot_start
    if not layout.extent.contains(x, y) or layout.obstacle_clearance_m(x, y) < ROBOT_RADIUS_M:
        r.fail("robot.start", f"({x}, {y}) is not in free space inside the house; the robot "
               f"needs {ROBOT_RADIUS_M} m clear of walls and furniture")
    rng = np.random.default_rng([scenario.seed, 101])
    placed: list[PlacedObject] = []
    for i, spec in enumerate(scenario.objects):
        placed.append(_place(r, i, spec, scenario, placed, rng))
    return dataclasses.replace(scenario, placed=tuple(placed))


def _object_spec(r: _Reader, obj: Any, key: str, layout: HouseLayout) -> ObjectSpec:
    if not isinstance(obj, dict):
        r.fail(key, "must be a table ([[objects]])")
    r.keys(obj, key + ".", _OBJECT_KEYS)
    kind = r.choice(obj, "kind", tuple(VARIANTS), key)
    variant = r.choice(obj, "variant", VARIANTS[kind], key)
    room_name = r.typed(obj, "room", str, prefix=key + ".")
    room = layout.resolve_room(room_name)
    if room is None:
        allowed = ", ".join(layout.room_names)
        raise ScenarioError(f"{r.source}: {key}.room: unknown room {room_name!r}; "
                            f"allowed: {allowed}")
    support = r.choice(obj, "support", SUPPORTS, key, default="floor")
    position = None
    if "position" in obj:
        px, py = r.numbers(obj["position"], f"{key}.position", 2)
        position = (px, py)
    yaw = None
    if "yaw" in obj:
        yaw = r.numbers([obj["yaw"]], f"{key}.yaw", 1)[0]
    return ObjectSpec(kind, variant, room.name, support, position, yaw)


def _tables_in(layout: HouseLayout, room: str) -> list[Furniture]:
    return [f for f in layout.furniture if f.room == room and f.is_support]


@dataclass
class _Placement:
    """What a fruit's pose must respect: its room, its tables and the fruit placed before it."""

    spec: ObjectSpec
    layout: HouseLayout
    room: Room
    radius: float
    tables: list[Furniture]
    placed: list[PlacedObject]
    robot_start: tuple[float, float, float]

    def problem(self, x: float, y: float) -> tuple[str, str] | None:
        """(key suffix, reason) if the pose is not allowed, else None."""
        spec, radius = self.spec, self.radius
        if not self.room.bounds.contains(x, y, margin_m=_WALL_MARGIN_M + radius * 0.5):
            b = self.room.bounds
            return ("position", f"({x:.2f}, {y:.2f}) is outside the {spec.room} "
                    f"(x {b.x_min_m}..{b.x_max_m}, y {b.y_min_m}..{b.y_max_m} m, "
                    f"less {_WALL_MARGIN_M} m from the walls)")
        if spec.support == "table":
            if not any(t.footprint.contains(x, y, margin_m=0.03) for t in self.tables):
                names = ", ".join(f"{t.name} at {t.footprint.centre}" for t in self.tables)
                return ("position", f"({x:.2f}, {y:.2f}) is not on a table of the {spec.room}; "
                        f"allowed: {names}")
        else:
            for f in self.layout.furniture:
                if f.footprint.distance_m(x, y) < radius * 0.6:
                    return ("position", f"({x:.2f}, {y:.2f}) is inside the {f.name}; "
                            "allowed: free floor, or support = \"table\"")
        for other in self.placed:
            gap = math.hypot(x - other.x_m, y - other.y_m)
            if gap < radius + nominal_footprint_radius_m(other.kind):
                return ("position", f"({x:.2f}, {y:.2f}) overlaps objects[{other.index}] at "
                        f"({other.x_m:.2f}, {other.y_m:.2f}); keep them "
                        f"{radius + nominal_footprint_radius_m(other.kind):.2f} m apart")
        sx, sy, _ = self.robot_start
        if math.hypot(x - sx, y - sy) < ROBOT_RADIUS_M + radius:
            return ("position", f"({x:.2f}, {y:.2f}) is under the robot's start")
        return None

    def draw(self, rng: np.random.Generator) -> tuple[float, float]:
        """A random candidate position: on one of the tables, or on the room's floor."""
        if self.spec.support == "table":
            t = self.tables[int(rng.integers(len(self.tables)))].footprint
            x = float(rng.uniform(t.x_min_m + 0.06, t.x_max_m - 0.06))
            y = float(rng.uniform(t.y_min_m + 0.06, t.y_max_m - 0.06))
        else:
            b = self.room.bounds
            x = float(rng.uniform(b.x_min_m + 0.3, b.x_max_m - 0.3))
            y = float(rng.uniform(b.y_min_m + 0.3, b.y_max_m - 0.3))
        return x, y


def _place(
    r: _Reader,
    index: int,
    spec: ObjectSpec,
    scenario: Scenario,
    placed: list[PlacedObject],
    rng: np.random.Generator,
) -> PlacedObject:
    """Resolve one object's pose, drawing what the file leaves to the seed, and check it."""
    layout = scenario.layout
    key = f"objects[{index}]"
    room = layout.room(spec.room)
    radius = nominal_footprint_radius_m(spec.kind)
    tables = _tables_in(layout, spec.room)
    if spec.support == "table" and not tables:
        r.fail(f"{key}.support", f"the {spec.room} has no table; allowed: floor")
    where = _Placement(spec, layout, room, radius, tables, placed, scenario.robot_start)
    yaw_rad = math.radians(spec.yaw_deg) if spec.yaw_deg is not None else rng.uniform(-math.pi,
                                                                                      math.pi)
    if spec.position_xy_m is not None:
        x, y = spec.position_xy_m
        bad = where.problem(x, y)
        if bad is not None:
            r.fail(f"{key}.{bad[0]}", bad[1])
    else:
        x, y = _random_position(r, key, where, rng)
    support_name = None
    base_z = 0.0
    if spec.support == "table":
        table = next(t for t in tables if t.footprint.contains(x, y))
        support_name, base_z = table.name, table.height_m
    return PlacedObject(
        index=index,
        kind=spec.kind,
        variant=spec.variant,
        room=spec.room,
        support=spec.support,
        support_name=support_name,
        x_m=float(x),
        y_m=float(y),
        base_z_m=base_z,
        yaw_rad=float(yaw_rad),
        instance_seed=int(scenario.seed * 1000 + index),
    )


def _random_position(r: _Reader, key: str, where: _Placement, rng: np.random.Generator
                     ) -> tuple[float, float]:
    """A drawn position that passes every check (floor fruit also keep clear of the stops)."""
    floor = where.spec.support != "table"
    driveable = _driveable(where.layout, where.robot_start) if floor else None
    for _ in range(2000):
        x, y = where.draw(rng)
        if where.problem(x, y) is None and (not floor or (
                _clear_of_stops(where.layout, where.room, x, y)
                and _in_reach_of(driveable, x, y))):
            return x, y
    return r.fail(key, f"found no free spot for it in the {where.spec.room}; give a position")


def _in_reach_of(driveable: tuple[np.ndarray, np.ndarray] | None, x: float, y: float) -> bool:
    """Whether one of the driveable points (:func:`_driveable`) lies near a floor position.

    A pocket the furniture closes off (a bed and a wardrobe a few centimetres apart) is floor
    no robot reaches; a fruit drawn there would be a search for what cannot be fetched.
    """
    if driveable is None or driveable[0].size == 0:
        return True
    xs, ys = driveable
    return bool(np.min(np.hypot(xs - x, ys - y)) <= _FLOOR_REACH_M)


@functools.lru_cache(maxsize=32)
def _driveable(layout: HouseLayout, start: tuple[float, float, float]
               ) -> tuple[np.ndarray, np.ndarray]:
    """The free points connected to the start (none if the start is not free)."""
    clear = clearance_grid(layout.extent, layout.walls, layout.furniture, _REACH_GRID_M)
    reach = clear.reachable_from(start[:2], ROBOT_RADIUS_M)
    return clear.xs[reach], clear.ys[reach]


def _clear_of_stops(layout: HouseLayout, room: Room, x: float, y: float) -> bool:
    """Whether a random floor position leaves the robot's stops and doorways free."""
    goal, corner, door = _STOP_CLEARANCE_M
    if math.dist((x, y), room.goal_xy_m) < goal:
        return False
    if any(math.dist((x, y), c) < corner for c in room.corners_xy_m):
        return False
    return all(math.dist((x, y), d.opening.centre) >= door for d in layout.doorways)


class _Reader(TomlReader):
    """The scenario's reader: every problem is a ScenarioError."""

    def __init__(self, source: str) -> None:
        super().__init__(source, ScenarioError)
