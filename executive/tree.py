"""The fetch tree, composed from small factories (py_trees idioms, not one long function).

```
Executive (Parallel: succeeds when FetchAndReport does)
├── Sensors2BB (Sequence): Camera2BB, Scan2BB, Odometry2BB, SensorHealth, Localise,
│                          MarkObstacles
└── FetchAndReport (Sequence, memory)
    ├── Mission (Selector, memory)
    │   ├── SensorGuard (ends it when a sensor fault lasts) > MissionLimit (timeout)
    │   │   └── Steps (Sequence, memory)
    │   │       ├── Understand: Transcribe, ParseCommand, StartImagine (in the background)
    │   │       ├── GoToRoom: Retry(Timeout(SampleGoal, PlanPath, FollowPath))
    │   │       ├── Imagine: the pictures (or ClosedSetClass, the baseline's class)
    │   │       ├── FindAndReach: Retry, up to three attempts (TreeConfig.attempts)
    │   │       │   └── Attempt: StillLooking, Search, Timeout(AlignAndApproach), ReachIt
    │   │       │       Search: PlanSearch, CornerTour (Repeat: NextPlace, GoToPlace,
    │   │       │               Turn: RotateScan, RotateScan x2), Found or NotFound
    │   │       │       AlignAndApproach: StartTrack, Reach (Selector: FollowBox,
    │   │       │               DriveRound: the detour's legs, LookForObject, FollowBox again)
    │   │       │       ReachIt (Selector): InReach, ReachOnSupport (PlanReach, GoToSide,
    │   │       │               FaceStop, DriveIn, FaceObjectOnTable, InReachNow)
    │   │       └── Fetched
    │   └── Conclude (records why the steps failed)
    └── Report
```
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import ComparisonExpression, ParallelPolicy, Status

from behaviours import keys
from behaviours.approach import (
    AlignOnBox,
    ApproachConfig,
    DetourPlanned,
    DriveToBox,
    LastStretch,
    LookForObject,
    StartTrack,
)
from behaviours.arm import (
    RAISED_M,
    ArmMove,
    CheckHeld,
    Descend,
    Hold,
    KeepHolding,
    LocateFruit,
    Release,
    StowArm,
)
from behaviours.command import ClosedSetClass, Imagine, ParseCommand, StartImagine, Transcribe
from behaviours.motion import BackUp, DriveOnHeading, TurnTo
from behaviours.navigate import (
    FollowPath,
    GoalSource,
    MarkObstacles,
    PlanPath,
    Radius,
    SampleGoal,
)
from behaviours.outcome import Outcome
from behaviours.reach import AtApproach, CheckReach, PlanReach
from behaviours.report import Conclude, Declare, Report, SensorGuard, SimTimeout
from behaviours.search import NextPlace, PlanSearch, RotateScan, StayHere
from behaviours.sensors import Camera2BB, Localise, Odometry2BB, Scan2BB, SensorHealth
from executive.detectors import DETECTORS
from navigation.grasp import GraspConfig, Point, hand_over_point, hover_point
from perception.locate import GraspPoint
from perception.magnify import MAGNIFY_ZOOM
from perception.matcher import MatchConfig
from perception.support import Support
from sim_world.house import HouseLayout

IMAGINE_POOL = 32
"""Pictures drawn per command, of which four are kept: those whose objects show the hues the
colour words name, the fruit classifier's likeliest of the described class among those equal
in that (perception.imagination.keep_said_colours). Measured: docs/experiment-log.md."""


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
        fault_limit_s: A sensor fault that lasts this long ends the mission (DESIGN.md:
            shorter ones must not change the outcome).
        goto_limit_s: Limit of one drive to a goal.
        approach_limit_s: Limit of the approach.
        match: Per-frame match settings (threshold and all).
        approach: Algorithm 5's settings.
        attempts: Searches and approaches, each from where the last one ended (an object
            lost, or seen beyond what stopped the approach, leaves a place to go round to).
        detector: ``imagination`` (the robot that imagines) or ``closed-set`` (the
            evaluation's baseline: a classifier of the training classes, nothing imagined).
        deliver: After reaching it, pick it up and bring it to the person (``delivered``).
        grasp: The arm's moves.
        person_radius_m: The robot stops this near the person's position, or nearer.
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
    fault_limit_s: float = 30.0
    goto_limit_s: float = 90.0
    approach_limit_s: float = 60.0
    match: MatchConfig = field(default_factory=MatchConfig)
    approach: ApproachConfig = field(default_factory=ApproachConfig)
    attempts: int = 3
    detector: str = "imagination"
    deliver: bool = False
    grasp: GraspConfig = field(default_factory=GraspConfig)
    person_radius_m: float = 0.3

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


def sensors_branch() -> py_trees.behaviour.Behaviour:
    """Data gathering and the sensors' health, every tick."""
    camera = Camera2BB()
    return py_trees.composites.Sequence("Sensors2BB", memory=False, children=[
        camera, Scan2BB(), Odometry2BB(), SensorHealth(camera), Localise(), MarkObstacles()])


def understand(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Transcribe (if audio), parse, and start imagining (not for the closed-set baseline)."""
    start = ([StartImagine(config.imagined, config.imagine_pool)]
             if config.detector == "imagination" else [])
    return py_trees.composites.Sequence("Understand", memory=True, children=[
        Transcribe(), ParseCommand(layout.room_aliases), *start])


def reference(config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """What the search matches against: the imagined pictures, or the closed-set class."""
    return Imagine() if config.detector == "imagination" else ClosedSetClass()


def go_to(name: str, desired: GoalSource, config: TreeConfig, radius_m: Radius,
          reads: tuple[str, ...] = ()) -> py_trees.behaviour.Behaviour:
    """Sample a goal, plan and drive; retried with a fresh goal when any step fails."""
    dt = 1.0 / config.control_hz
    attempt = py_trees.composites.Sequence(f"{name} attempt", memory=True, children=[
        SampleGoal(desired, radius_m, reads=reads, name=f"SampleGoal {name}"),
        PlanPath(name=f"PlanPath {name}"), FollowPath(dt, name=f"FollowPath {name}")])
    return py_trees.decorators.Retry(name, SimTimeout(attempt, config.goto_limit_s,
                                                      name=f"Timeout {name}"),
                                     config.goal_retries)


def turns(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """The plain and the magnified turn, each with its timeout; both match in the room only."""
    rooms = {room.name: room.bounds for room in layout.rooms}
    plain = RotateScan(1.0, config.scan_radps, config.match, whole_turn=config.whole_turn,
                       rooms=rooms, name="RotateScan")
    magnified = RotateScan(config.magnify_zoom, config.scan_radps, config.match,
                           whole_turn=config.whole_turn, rooms=rooms,
                           name=f"RotateScan x{config.magnify_zoom:g}")
    return py_trees.composites.Selector("Turn", memory=True, children=[
        SimTimeout(b, config.rotate_limit_s, name=f"Timeout {b.name}") for b in (plain, magnified)])


def _place_goal(bb: Any) -> tuple[float, float]:
    x, y = bb.get(keys.PLACE).xy_m
    return float(x), float(y)


def _place_radius(bb: Any) -> float:
    return float(bb.get(keys.PLACE).radius_m)


def search(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Algorithm 2 over a queue of places: here, each sighting, the corners; else not found.

    CornerTour repeats one visit (take the next place, go there, turn plainly then
    magnified) until a turn matches or no place is left. Reaching a place is best effort:
    turning from wherever the robot got to helps.
    """
    reach = py_trees.decorators.FailureIsSuccess("Reach place", go_to(
        "GoToPlace", _place_goal, config, _place_radius, reads=(keys.PLACE,)))
    visit = py_trees.composites.Sequence("Visit", memory=True, children=[
        NextPlace(),
        py_trees.composites.Selector("Get there", memory=True, children=[StayHere(), reach]),
        py_trees.decorators.FailureIsSuccess("Turn there", turns(layout, config))])
    tour = py_trees.decorators.Repeat("CornerTour", visit, num_success=-1)
    matched = py_trees.behaviours.CheckBlackboardVariableValue(
        "Matched", ComparisonExpression(keys.MATCH, None, operator.is_not))
    not_found = Declare(Outcome("not_found", "task done, no matched object in the room"),
                        Status.FAILURE, name="NotFound")
    return py_trees.composites.Sequence("Search", memory=True, children=[
        PlanSearch(layout), py_trees.decorators.FailureIsSuccess("Tour over", tour),
        py_trees.composites.Selector("Found", memory=True, children=[matched, not_found])])


def _attr(name: str) -> Any:
    return lambda plan: getattr(plan, name)


def align_and_approach(config: ApproachConfig) -> py_trees.behaviour.Behaviour:
    """Algorithm 5: track, align and drive up; round an obstacle once, then on again."""
    def follow(suffix: str, may_detour: bool) -> py_trees.behaviour.Behaviour:
        return py_trees.composites.Sequence(f"FollowBox{suffix}", memory=True, children=[
            AlignOnBox(config, name=f"AlignOnBox{suffix}"),
            DriveToBox(config, may_detour, name=f"DriveToBox{suffix}"),
            LastStretch(config, name=f"LastStretch{suffix}")])

    c, d = config, keys.DETOUR
    drive_round = py_trees.composites.Sequence("DriveRound", memory=True, children=[
        DetourPlanned(),
        BackUp("BackUp", d, _attr("back_m"), c.speed_mps),
        TurnTo("TurnOut", d, _attr("out_heading_rad"), c.turn_radps),
        DriveOnHeading("DriveOut", d, _attr("out_m"), c.speed_mps, c.detour.clear_m),
        TurnTo("TurnBack", d, _attr("heading_rad"), c.turn_radps),
        DriveOnHeading("DrivePast", d, _attr("past_m"), c.speed_mps, c.detour.clear_m),
        TurnTo("FaceObject", d, _attr("face_xy_m"), c.turn_radps),
        LookForObject(config), follow(" again", False)])
    reach = py_trees.composites.Selector("Reach", memory=True, children=[
        follow("", True), drive_round])
    return py_trees.composites.Sequence("AlignAndApproach", memory=True, children=[
        StartTrack(config), reach])


def supports_of(layout: HouseLayout) -> list[Support]:
    """The map's tables, as the reach checks take them."""
    return [Support(f.name, (f.footprint.x_min_m, f.footprint.y_min_m, f.footprint.x_max_m,
                             f.footprint.y_max_m), f.height_m)
            for f in layout.furniture if f.is_support]


def reach_it(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """In reach where the approach stopped; or round the table to its nearest free side."""
    c, r, supports = config.approach, keys.REACH, supports_of(layout)
    to_side = py_trees.composites.Selector("Get to the side", memory=True, children=[
        AtApproach(), go_to("GoToSide", lambda bb: bb.get(r).approach_xy, config,
                            c.reach.approach_radius_m, reads=(r,))])
    on_support = py_trees.composites.Sequence("ReachOnSupport", memory=True, children=[
        PlanReach(c.reach), to_side,
        TurnTo("FaceStop", r, _attr("stop_xy"), c.turn_radps, in_map=True),
        DriveOnHeading("DriveIn", r, _attr("stop_xy"), c.speed_mps / 2, c.reach.stop_laser_m,
                       in_map=True, limit_m=c.reach.drive_in_limit_m),
        TurnTo("FaceObjectOnTable", keys.SUPPORT, lambda on: on.xy, c.turn_radps, in_map=True),
        CheckReach(supports, c, declare=True, name="InReachNow")])
    return py_trees.composites.Selector("ReachIt", memory=True, children=[
        CheckReach(supports, c), on_support])


def find_and_reach(layout: HouseLayout, config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Search, approach and reach; if any fails, search again from where the robot is.

    A box the approach lost is rejected, so the next search does not take it again; an
    object seen beyond what stopped the approach leaves a lead the next search visits first.
    A declared outcome (``not_found``, ``out_of_reach``) ends the retries: StillLooking fails.
    """
    still_looking = py_trees.behaviours.CheckBlackboardVariableValue(
        "StillLooking", ComparisonExpression(keys.OUTCOME, None, operator.is_))
    approach = SimTimeout(align_and_approach(config.approach), config.approach_limit_s,
                          name="Timeout AlignAndApproach")
    attempt = py_trees.composites.Sequence("Attempt", memory=True, children=[
        still_looking, search(layout, config), approach, reach_it(layout, config)])
    return py_trees.decorators.Retry("FindAndReach", attempt, num_failures=config.attempts)


def _up_from_here(height_m: float) -> Any:
    return lambda bb, state: (state.tip_m[0], state.tip_m[1], max(state.tip_m[2], height_m))


def _person_in_base(bb: Any) -> tuple[float, float]:
    """The person's position in the robot's frame, by the pose estimate."""
    (px, py), (x, y, yaw) = bb.get(keys.PERSON), (float(v) for v in bb.get(keys.POSE))
    dx, dy = px - x, py - y
    return (dx * math.cos(yaw) + dy * math.sin(yaw), -dx * math.sin(yaw) + dy * math.cos(yaw))


def pick(config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Pick the reached fruit up: two tries, each from a fresh look; then draw it back."""
    g = config.grasp

    def ready(bb: Any, state: Any) -> Point:
        return g.ready_m

    def over(bb: Any, state: Any) -> Point:
        grasp = bb.get(keys.GRASP)
        return hover_point(grasp.x_m, grasp.y_m, grasp.top_m, grasp.below_m, g)

    def rise(bb: Any, state: Any) -> Point:
        return g.ready_m[0], g.ready_m[1], max(g.ready_m[2], over(bb, state)[2])

    def lifted(bb: Any, state: Any) -> Point:
        x, y, z = bb.get(keys.HOLD).touch_m
        return x, y, z + g.lift_m

    # Up over the ready point before going out, and back at the lift's height: a table's edge
    # stands just ahead of the ready point, below it, and the cup or the fruit would catch it.
    # Each attempt starts with the cup empty: a failed one may have sealed on the fruit.
    attempt = py_trees.composites.Sequence("PickAttempt", memory=True, children=[
        Release("EmptyCup"),
        ArmMove("ArmUp", _up_from_here(g.ready_m[2]), config=g),
        ArmMove("ArmReady", ready, straight_line=False, config=g),
        LocateFruit(config.approach),
        ArmMove("ArmRise", rise, reads=(keys.GRASP,), config=g),
        ArmMove("ArmOver", over, reads=(keys.GRASP,), config=g),
        Descend(g),
        ArmMove("Lift", lifted, reads=(keys.HOLD,), config=g, at_least_m=g.lift_m / 3),
        CheckHeld(why="nothing held after the touch")])
    tries = py_trees.decorators.Retry("Grasp", attempt, num_failures=2)
    give_up = py_trees.composites.Sequence("GiveUp", memory=True, children=[
        Release("LetGo"),
        Conclude(tries, "PickFailed", "could not pick it up, twice: ", Status.FAILURE)])
    picked = py_trees.composites.Selector("PickUp", memory=True, children=[tries, give_up])

    def back(bb: Any, state: Any) -> Point:
        return g.back_x_m, g.ready_m[1], max(state.tip_m[2], g.ready_m[2])

    def off_table(grasp: GraspPoint) -> float:
        return g.off_table_m if grasp.below_m > RAISED_M else 0.0

    # It carries the fruit at the ready pose, over the base's front: folding back over the
    # tray swings the forearm round through the fruit's way (the elbow turns the other way
    # there) and knocks it off.
    return py_trees.composites.Sequence("Pick", memory=True, children=[
        picked, ArmMove("ArmBack", back, config=g),
        BackUp("OffTable", keys.GRASP, off_table, speed_mps=0.1),
        ArmMove("ArmCarry", ready, config=g),
        CheckHeld(why="dropped it drawing the arm back", name="HeldBack")])


def hand_over(config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """At the person: put the fruit down on the line to them, let go, stow the arm."""
    g = config.grasp

    def place(bb: Any, state: Any) -> Point:
        hold: Hold = bb.get(keys.HOLD)
        return hand_over_point(_person_in_base(bb), hold.height_m, g)

    def out(bb: Any, state: Any) -> Point:
        x, y, _ = place(bb, state)
        return x, y, g.ready_m[2]

    reads = (keys.HOLD, keys.PERSON, keys.POSE)
    # Out at the ready height, then down: the straight line from the ready point to a low
    # place passes too near the base for the arm to fold. A drop on the way is a failure.
    moves = py_trees.composites.Sequence("PutDownMoves", memory=True, children=[
        ArmMove("OverPlace", out, reads=reads, config=g),
        ArmMove("Lower", place, reads=reads, config=g)])
    put_down = py_trees.composites.Parallel(
        "PutDown", policy=ParallelPolicy.SuccessOnSelected([moves], synchronise=False),
        children=[KeepHolding(why="dropped it putting it down", name="HoldingDown"), moves])
    return py_trees.composites.Sequence("HandOver", memory=True, children=[
        CheckHeld(why="dropped it on the way", name="StillHeld"),
        ArmMove("HandReady", lambda bb, state: g.ready_m, config=g),
        put_down,
        Release(),
        ArmMove("ArmClear", _up_from_here(g.ready_m[2]), config=g),
        ArmMove("EmptyReady", lambda bb, state: g.ready_m, config=g),
        StowArm("StowEmpty")])


def deliver(config: TreeConfig) -> py_trees.behaviour.Behaviour:
    """Pick it up, carry it to the person (the same A*, stopping if it drops), hand it over."""
    c = config.approach
    go = go_to("CarryTo", lambda bb: tuple(bb.get(keys.PERSON)), config,
               config.person_radius_m, reads=(keys.PERSON,))
    carry = py_trees.composites.Parallel(
        "Carry", policy=ParallelPolicy.SuccessOnSelected([go], synchronise=False),
        children=[KeepHolding(why="dropped it on the way"), go])
    return py_trees.composites.Sequence("Deliver", memory=True, children=[
        pick(config), carry,
        TurnTo("FacePerson", keys.PERSON, lambda xy: (float(xy[0]), float(xy[1])),
               c.turn_radps, in_map=True),
        hand_over(config),
        Declare(Outcome("delivered", "picked it up and put it down at the person"),
                Status.SUCCESS, name="Delivered")])


def create_root(layout: HouseLayout, config: TreeConfig | None = None
                ) -> py_trees.behaviour.Behaviour:
    """The whole fetch tree for a house."""
    config = config or TreeConfig()

    def room_goal(bb: Any) -> tuple[float, float]:
        room = layout.resolve_room(bb.get(keys.ROOM))
        if room is None:
            raise KeyError(f"unknown room {bb.get(keys.ROOM)!r}")
        return room.goal_xy_m

    steps = py_trees.composites.Sequence("Steps", memory=True, children=[
        understand(layout, config),
        go_to("GoToRoom", room_goal, config, config.goal_radius_m),
        reference(config),
        find_and_reach(layout, config),
        deliver(config) if config.deliver else
        Declare(Outcome("fetched", "stopped at the matched object"), Status.SUCCESS,
                name="Fetched"),
    ])
    mission = py_trees.composites.Selector("Mission", memory=True, children=[
        SensorGuard(SimTimeout(steps, config.mission_limit_s, name="MissionLimit"),
                    config.fault_limit_s),
        Conclude(steps)])
    fetch_and_report = py_trees.composites.Sequence("FetchAndReport", memory=True,
                                                    children=[mission, Report()])
    return py_trees.composites.Parallel(
        # synchronise=False: the sensors branch succeeds every tick and must run every tick.
        "Executive",
        policy=ParallelPolicy.SuccessOnSelected([fetch_and_report], synchronise=False),
        children=[sensors_branch(), fetch_and_report])
