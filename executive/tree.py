"""The fetch tree, composed from small factories (py_trees idioms, not one long function).

```
Executive (Parallel: succeeds when FetchAndReport does)
├── Sensors2BB (Sequence): Camera2BB, Scan2BB, Odometry2BB, Localise
└── FetchAndReport (Sequence, memory)
    ├── Mission (Selector, memory)
    │   ├── Timeout (mission limit)
    │   │   └── Steps (Sequence, memory)
    │   │       ├── Understand: Transcribe, ParseCommand, Imagine
    │   │       ├── GoToRoom: Retry(Timeout(SampleGoal, PlanPath, FollowPath))
    │   │       ├── Search (Selector, memory): RotateScan, RotateScan x2,
    │   │       │   CornerTour (Selector: per corner GoTo, RotateScan, RotateScan x2),
    │   │       │   Declare not_found (FAILURE)
    │   │       ├── Approach (Selector, memory): Timeout(AlignAndApproach),
    │   │       │   Search again (Sequence): a second Search, Timeout(AlignAndApproach)
    │   │       └── Declare fetched
    │   └── Conclude (records why the steps failed)
    └── Report
```
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Access, ParallelPolicy, Status

from behaviours import keys
from behaviours.approach import AlignAndApproach, ApproachConfig
from behaviours.command import ClosedSetClass, Imagine, ParseCommand, Transcribe
from behaviours.navigate import FollowPath, GoalSource, PlanPath, SampleGoal
from behaviours.outcome import Outcome
from behaviours.report import Conclude, Declare, Report, SimTimeout
from behaviours.search import RotateScan, TakeSighting
from behaviours.sensors import Camera2BB, Localise, Odometry2BB, Scan2BB
from perception.magnify import MAGNIFY_ZOOM
from perception.matcher import MatchConfig
from sim_world.house import HouseLayout, Room

DETECTORS = ("imagination", "closed-set")


IMAGINE_POOL = 32
"""Pictures drawn per command, of which four are kept: those whose objects show the hues the
colour words name, and among those equal in that, the ones the fruit classifier finds likeliest
to be the described class (perception.imagination.keep_said_colours; a description with
neither a hue nor a class the classifier knows draws four). On the disambiguation suite's
seeds 340-347 (six each, `--seed-offset 40`, seeds nothing was chosen on), by the colour words
alone against the first four draws: the greenish orange fetched 5 of 6 times instead of 3 (the
fresh orange taken 0 times instead of 2), 13 of 24 in all against 12; with the classifier's
ranking and the painted hue (perception.imagination.paint_said_colour) as well, 15 of 24
(README, Evaluation). It costs about a second once per command, a k-means object mask per
draw."""


@dataclass(frozen=True)
class TreeConfig:
    """Settings of the fetch tree (times are simulated seconds).

    Attributes:
        control_hz: Tick rate.
        imagined: Pictures imagined per command.
        imagine_pool: Pictures drawn, of which the ``imagined`` that the description's colour
            words, then the fruit classifier, fit best are kept
            (perception.imagination.keep_said_colours); None: as many as are kept. See
            :data:`IMAGINE_POOL`.
        scan_radps: Turn rate of the search rotations.
        whole_turn: Each rotation turns the whole way and goes back to its best match
            (False: stops at the first frame with a match, the paper's Algorithm 2).
        magnify_zoom: Camera zoom of the second rotation.
        goal_retries: Attempts to reach a goal (each resamples it).
        goal_radius_m: Radius of Algorithm 1's disc around the room's stored goal.
        mission_limit_s: The whole mission's limit.
        goto_limit_s: Limit of one drive to a goal.
        approach_limit_s: Limit of the approach.
        match: Per-frame match settings (threshold and all).
        approach: Algorithm 5's settings.
        detector: ``imagination`` (the robot that imagines) or ``closed-set`` (the
            evaluation's baseline: a classifier of the training classes, nothing imagined).
    """

    control_hz: float = 10.0
    imagined: int = 4
    imagine_pool: int | None = IMAGINE_POOL
    scan_radps: float = 0.5
    whole_turn: bool = True
    magnify_zoom: float = MAGNIFY_ZOOM
    goal_retries: int = 3
    goal_radius_m: float = 0.5
    mission_limit_s: float = 600.0
    goto_limit_s: float = 90.0
    approach_limit_s: float = 60.0
    match: MatchConfig = field(default_factory=MatchConfig)
    approach: ApproachConfig = field(default_factory=ApproachConfig)
    detector: str = "imagination"

    def __post_init__(self) -> None:
        if self.detector not in DETECTORS:
            raise ValueError(f"detector {self.detector!r}: allowed {', '.join(DETECTORS)}")
        if self.imagine_pool is not None and not self.imagined <= self.imagine_pool <= 64:
            raise ValueError(f"imagine_pool {self.imagine_pool}: allowed {self.imagined}..64 "
                             f"(at least the {self.imagined} pictures kept)")

    @property
    def rotate_limit_s(self) -> float:
        """A full turn and a half (the way back to the best match) with a margin."""
        return 2.0 * math.tau / self.scan_radps + 5.0


def corner_order(room: Room) -> list[tuple[float, float]]:
    """The room's corners as a tour: nearest first from the stored goal, then nearest next."""
    left = list(room.corners_xy_m)
    here = room.goal_xy_m
    tour = []
    while left:
        nxt = min(left, key=lambda c: math.dist(c, here))
        left.remove(nxt)
        tour.append(nxt)
        here = nxt
    return tour


def sensors_branch() -> py_trees.behaviour.Behaviour:
    """Data gathering, every tick."""
    return py_trees.composites.Sequence("Sensors2BB", memory=False, children=[
        Camera2BB(), Scan2BB(), Odometry2BB(), Localise()])


def understand(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Transcribe (if audio), parse, imagine (or, for the closed-set baseline, pick the class)."""
    reference = (Imagine(config.imagined, config.imagine_pool) if config.detector == "imagination"
                 else ClosedSetClass())
    return py_trees.composites.Sequence("Understand", memory=True, children=[
        Transcribe(), ParseCommand(layout.room_aliases), reference])


def go_to(name: str, desired: GoalSource, config: TreeConfig, radius_m: float
          ) -> py_trees.behaviour.Behaviour:
    """Sample a goal, plan and drive; retried with a fresh goal when any step fails."""
    dt = 1.0 / config.control_hz
    attempt = py_trees.composites.Sequence(f"{name} attempt", memory=True, children=[
        SampleGoal(desired, radius_m, name=f"SampleGoal {name}"),
        PlanPath(name=f"PlanPath {name}"), FollowPath(dt, name=f"FollowPath {name}")])
    return py_trees.decorators.Retry(name, SimTimeout(attempt, config.goto_limit_s,
                                                      name=f"Timeout {name}"),
                                     config.goal_retries)


def rotations(layout: HouseLayout, suffix: str, config: TreeConfig
              ) -> list[py_trees.behaviour.Behaviour]:
    """The plain and the magnified turn, each with its timeout; both match in the room only."""
    rooms = {room.name: room.bounds for room in layout.rooms}
    plain = RotateScan(1.0, config.scan_radps, config.match, whole_turn=config.whole_turn,
                       rooms=rooms, name=f"RotateScan{suffix}")
    magnified = RotateScan(config.magnify_zoom, config.scan_radps, config.match,
                           whole_turn=config.whole_turn, rooms=rooms,
                           name=f"RotateScan x{config.magnify_zoom:g}{suffix}")
    return [SimTimeout(b, config.rotate_limit_s, name=f"Timeout {b.name}")
            for b in (plain, magnified)]


def _room(layout: HouseLayout, bb: Any) -> Room:
    room = layout.resolve_room(bb.get(keys.ROOM))
    if room is None:
        raise KeyError(f"unknown room {bb.get(keys.ROOM)!r}")
    return room


def corner_tour(layout: HouseLayout, config: TreeConfig, suffix: str = ""
                ) -> py_trees.behaviour.Behaviour:
    """Visit the commanded room's corners in tour order: both turns at each, then a closer look."""
    corners = []
    for k in range(4):
        def desired(bb: Any, k: int = k) -> tuple[float, float]:
            return corner_order(_room(layout, bb))[k]

        # Reaching a corner is best effort: scanning from wherever the robot got to helps.
        reach = py_trees.decorators.FailureIsSuccess(
            f"Reach corner {k + 1}{suffix}",
            go_to(f"GoToCorner{k + 1}{suffix}", desired, config, 0.2))
        turns = rotations(layout, f" c{k + 1}{suffix}", config)
        scans = py_trees.composites.Selector(
            f"Scan corner {k + 1}{suffix}", memory=True,
            children=[*turns, look_closer(layout, config, f" c{k + 1}{suffix}")])
        corners.append(py_trees.composites.Sequence(f"Corner {k + 1}{suffix}", memory=True,
                                                    children=[reach, scans]))
    return py_trees.composites.Selector(f"CornerTour{suffix}", memory=True, children=corners)


def look_closer(layout: HouseLayout, config: TreeConfig, suffix: str = ""
                ) -> py_trees.behaviour.Behaviour:
    """Drive nearer a turn's best box that was not seen again, and turn there (both turns).

    Fails at once without a sighting (behaviours.search.TakeSighting), so that the tree moves
    on. Reaching the goal is best effort, as at a corner.
    """
    reader = py_trees.blackboard.Client(name=f"LookCloser{suffix} goal")
    reader.register_key(keys.LOOK_GOAL, access=Access.READ)

    def desired(_bb: Any) -> tuple[float, float]:
        goal = reader.get(keys.LOOK_GOAL)
        return float(goal[0]), float(goal[1])

    reach = py_trees.decorators.FailureIsSuccess(
        f"Reach sighting{suffix}", go_to(f"GoToSighting{suffix}", desired, config, 0.3))
    scans = py_trees.composites.Selector(f"Scan sighting{suffix}", memory=True,
                                         children=rotations(layout, f" s{suffix}", config))
    return py_trees.composites.Sequence(f"LookCloser{suffix}", memory=True, children=[
        TakeSighting(name=f"TakeSighting{suffix}"), reach, scans])


def search(layout: HouseLayout, config: TreeConfig, suffix: str = ""
           ) -> py_trees.behaviour.Behaviour:
    """Algorithm 2: turn, turn magnified, look closer, tour the corners; else not found."""
    not_found = Declare(Outcome("not_found", "task done, no matched object in the room"),
                        Status.FAILURE, name=f"NotFound{suffix}")
    return py_trees.composites.Selector(f"Search{suffix}", memory=True, children=[
        *rotations(layout, suffix, config), look_closer(layout, config, suffix),
        corner_tour(layout, config, suffix), not_found])


def approach(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Algorithm 5, and a second search if it loses the object.

    The second search starts from where the robot is and skips the lost box's place, so a
    box that only looked like the object from afar is not taken twice.
    """

    def timed(suffix: str) -> py_trees.behaviour.Behaviour:
        return SimTimeout(AlignAndApproach(config.approach, name=f"AlignAndApproach{suffix}"),
                          config.approach_limit_s, name=f"Timeout AlignAndApproach{suffix}")

    again = py_trees.composites.Sequence("Search again", memory=True, children=[
        search(layout, config, " again"), timed(" again")])
    return py_trees.composites.Selector("Approach", memory=True, children=[timed(""), again])


def create_root(layout: HouseLayout, config: TreeConfig | None = None
                ) -> py_trees.behaviour.Behaviour:
    """The whole fetch tree for a house."""
    config = config or TreeConfig()

    def room_goal(bb: Any) -> tuple[float, float]:
        return _room(layout, bb).goal_xy_m

    steps = py_trees.composites.Sequence("Steps", memory=True, children=[
        understand(layout, config),
        go_to("GoToRoom", room_goal, config, config.goal_radius_m),
        search(layout, config),
        approach(layout, config),
        Declare(Outcome("fetched", "stopped at the matched object"), Status.SUCCESS,
                name="Fetched"),
    ])
    mission = py_trees.composites.Selector("Mission", memory=True, children=[
        SimTimeout(steps, config.mission_limit_s, name="MissionLimit"), Conclude(steps)])
    fetch_and_report = py_trees.composites.Sequence("FetchAndReport", memory=True,
                                                    children=[mission, Report()])
    return py_trees.composites.Parallel(
        # synchronise=False: the sensors branch succeeds every tick and must run every tick.
        "Executive",
        policy=ParallelPolicy.SuccessOnSelected([fetch_and_report], synchronise=False),
        children=[sensors_branch(), fetch_and_report])
