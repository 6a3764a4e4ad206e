"""The runner: ticks the fetch tree in lock-step with the simulation and keeps the record.

Each control period: tick the tree once, then step the world ``physics_hz / control_hz``
physics steps (STYLE.md 9: not py_trees' tick_tock, which sleeps on the wall clock). The
run is deterministic for a scenario and seed. While it runs, events go to
``events.jsonl`` line by line (flushed, so a crash loses nothing); at the end the folder
gets the final snapshot, ``summary.json``, the imagined images, the map picture and the
camera GIF (see :mod:`executive.run_folder`). The executive reads only the robot interface;
the world's ground truth is read here for scoring and pictures, never by the tree.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from behaviours import keys
from executive.progress import PhaseLines
from executive.run_folder import RunRecorder
from executive.scoring import (
    claimed_object,
    delivery_scores,
    path_efficiency,
    score_against_ground_truth,
)
from executive.services import Services, load_services
from executive.snapshots import ran_snapshot, unicode_tree
from executive.tree import TreeConfig, create_root
from perception.matcher import threshold_of
from sim_world.scenario import Scenario
from sim_world.world import World

DELIVERY_PHASES = ("Pick", "CarryTo", "HandOver")
DELIVERY_FRAME_EVERY = 5
"""Ticks between the delivery's pictures from outside (pictures only: the robot sees none)."""
PHASES = ("Understand", "GoToRoom", "Imagine", "Search", "Timeout AlignAndApproach", "ReachIt",
          *DELIVERY_PHASES, "Report")


@dataclass(frozen=True)
class FetchOptions:
    """One mission.

    Attributes:
        scenario: The world, the objects and (unless overridden) the command.
        out_dir: The run folder.
        snapshots: ``change``, ``every``, ``final`` or ``none``.
        unicode: Snapshots with unicode symbols rather than ASCII.
        gui: Open the pybullet GUI.
        tree: The tree's settings.
        gif_every: Keep every n-th camera frame in the GIF.
        progress: Announce the model loading and each phase on the terminal (rich).
        view_port: Serve the live web view on 127.0.0.1 at this port (0: any free port;
            None: no view).
        on_view: Called with the view's address once it serves.
    """

    scenario: Scenario
    out_dir: Path
    snapshots: str = "change"
    unicode: bool = False
    gui: bool = False
    tree: TreeConfig = dataclasses.field(default_factory=TreeConfig)
    gif_every: int = 2
    progress: bool = False
    view_port: int | None = None
    on_view: Callable[[str], None] | None = None


def _snapshot(root: py_trees.behaviour.Behaviour, unicode: bool,
              snapshot: py_trees.visitors.SnapshotVisitor | None = None) -> str:
    """The whole tree with its statuses (with ``snapshot``: as this tick visited it)."""
    if unicode:
        return unicode_tree(root, show_status=True)
    if snapshot is None:
        return str(py_trees.display.ascii_tree(root, show_status=True))
    return str(py_trees.display.ascii_tree(root, show_status=True, visited=snapshot.visited,
                                           previously_visited=snapshot.previously_visited))


def _status_changes(snapshot: py_trees.visitors.SnapshotVisitor,
                    nodes: dict[Any, py_trees.behaviour.Behaviour]
                    ) -> list[py_trees.behaviour.Behaviour]:
    """The nodes this tick visited whose status differs from the last tick's visit."""
    return [nodes[i] for i, status in snapshot.visited.items()
            if snapshot.previously_visited.get(i) != status]


_WATCHED = frozenset((keys.TEXT, keys.ROOM, keys.DESCRIPTION, keys.IMAGES, keys.GOAL_DESIRED,
                      keys.GOAL_ADJUSTED, keys.PATH, keys.MATCH, keys.ROTATIONS, keys.PLACE,
                      keys.DETOUR, keys.STOP, keys.REJECTED, keys.OUTCOME))
_WRITES = (py_trees.blackboard.ActivityType.WRITE.value,
           py_trees.blackboard.ActivityType.INITIALISED.value)


def _written_keys() -> dict[str, Any]:
    """The watched keys written since the last call, with their last values; clears the stream."""
    stream = py_trees.blackboard.Blackboard.activity_stream
    if stream is None:
        return {}
    written = {item.key: item.current_value for item in stream.data
               if item.activity_type in _WRITES and item.key in _WATCHED}
    stream.clear()
    return written


def _summarise(value: Any) -> Any:
    """A JSON-able short form of a blackboard value for the event log."""
    if value is None or isinstance(value, str | int | float | bool):
        return value
    if isinstance(value, tuple) and all(isinstance(v, float | int) for v in value):
        return [round(float(v), 3) for v in value]
    if isinstance(value, np.ndarray):
        return f"array{tuple(value.shape)}"
    if isinstance(value, list):
        return f"{len(value)} items"
    if dataclasses.is_dataclass(value):
        return repr(value)[:200]
    return type(value).__name__


def run_fetch(options: FetchOptions, services: Services | None = None,
              echo: Callable[[str], None] = print) -> dict[str, Any]:
    """Run one fetch mission in the simulator and write its run folder.

    Args:
        options: The mission.
        services: Loaded models (default: loaded once per process).
        echo: Where snapshots go.

    Returns:
        The summary (also written to ``summary.json``).
    """
    wall0 = time.perf_counter()
    scenario, config = options.scenario, options.tree
    lines = PhaseLines() if options.progress else None
    if services is None:
        with lines.loading("the models and the map") if lines else contextlib.nullcontext():
            services = load_services(scenario.layout, audio=scenario.command_audio is not None)
    py_trees.blackboard.Blackboard.clear()
    py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=100_000)
    rng = np.random.default_rng([scenario.seed, 301])
    root = create_root(scenario.layout, config)
    tree = py_trees.trees.BehaviourTree(root)
    recorder = RunRecorder(options.out_dir, scenario, gif_every=options.gif_every)
    with World(scenario, _world_config(options.gui)) as world:
        stack = services.navigation(rng)
        sx, sy, syaw = scenario.robot_start
        stack.localiser.start_at(sx, sy, math.radians(syaw))
        bb = _runner_client(scenario, services, stack)
        tree.setup(robot=world.robot, rng=rng)
        recorder.start(root, world, stack)
        view = _open_view(options, recorder)
        record = _TickRecord(root, bb, recorder, options, echo, stack, lines)
        tree.visitors.append(record.snapshot)
        steps_per_tick = round(world.config.physics_hz / config.control_hz)
        recorder.event(world.time_s, "start", command=scenario.command_text, seed=scenario.seed,
                       audio=str(scenario.command_audio or "") or None)
        try:
            _tick_until_done(tree, record, world, steps_per_tick)
        finally:
            world.robot.drive(0.0, 0.0)
            tree.shutdown()
            py_trees.blackboard.Blackboard.disable_activity_stream()
            for closing in (view, lines):
                if closing is not None:
                    closing.close()
        final = ran_snapshot(root, options.unicode)
        if options.snapshots == "final":
            echo(final)
        summary = _summary(bb, world, options, record)
        summary["wall_time_s"] = round(time.perf_counter() - wall0, 2)
        recorder.finish(summary, final, _get(bb, keys.IMAGES) or [], world, stack,
                        _get(bb, keys.PATH))
    return summary


def _tick_until_done(tree: py_trees.trees.BehaviourTree, record: _TickRecord, world: World,
                     steps_per_tick: int) -> None:
    """Tick, record and step the physics until the root has succeeded or failed."""
    root = tree.root
    while root.status not in (Status.SUCCESS, Status.FAILURE):
        started = time.perf_counter()
        running = set(record.phases.started)  # a tick counts for the phases it began in
        tree.tick()
        record.after_tick(world)
        if root.status in (Status.SUCCESS, Status.FAILURE):
            break
        world.step(steps_per_tick)
        record.phases.tick_took(time.perf_counter() - started, running)


def _runner_client(scenario: Scenario, services: Services, stack: Any
                   ) -> py_trees.blackboard.Client:
    """The runner's blackboard client: the command and the services written, the rest read."""
    bb = py_trees.blackboard.Client(name="runner")
    for key in (keys.UTTERANCE, keys.TEXT, keys.PERSON, keys.IMAGINE, keys.SIMILARITY,
                keys.PLANNER, keys.LOCALISER, keys.TRANSCRIBER, keys.CLASSIFIER):
        bb.register_key(key, access=py_trees.common.Access.WRITE)
    for key in (*_WATCHED, keys.POSE, keys.CAMERA, keys.CANDIDATES, keys.REFERENCE,
                keys.TRACK, keys.SUPPORT):
        bb.register_key(key, access=py_trees.common.Access.READ)
    bb.set(keys.UTTERANCE, scenario.command_audio)
    bb.set(keys.TEXT, scenario.command_text)
    bb.set(keys.PERSON, scenario.person_xy)
    bb.set(keys.IMAGINE, services.later("imaginer"))
    bb.set(keys.SIMILARITY, services.later("similarity"))
    bb.set(keys.PLANNER, stack)
    bb.set(keys.LOCALISER, stack.localiser)
    bb.set(keys.TRANSCRIBER, services.transcriber)
    bb.set(keys.CLASSIFIER, services.later("classifier"))
    return bb


class _TickRecord:
    """What each tick leaves: status and blackboard events, the frame, the poses, snapshots.

    Status changes come from py_trees' SnapshotVisitor (the nodes this tick visited), the
    blackboard's from its activity stream (the watched keys written this tick).
    """

    def __init__(self, root: py_trees.behaviour.Behaviour, bb: py_trees.blackboard.Client,
                 recorder: RunRecorder, options: FetchOptions,
                 echo: Callable[[str], None], stack: Any, lines: PhaseLines | None) -> None:
        self.root, self.bb, self.recorder, self.options, self.echo = (
            root, bb, recorder, options, echo)
        self.stack = stack
        self.snapshot = py_trees.visitors.SnapshotVisitor()
        self.nodes = {b.id: b for b in root.iterate()}
        self.phases = _PhaseClock(root, lines)
        self.ticks = 0
        self.faults_logged = 0
        self.first_motion_unix_s: float | None = None
        self.at_reach: tuple[Any, ...] | None = None  # the ground truth's score as the pick began
        self.driven_at_reach_m: float | None = None
        self.picked: list[int | None] = []  # the fruit held as the pick ended (ground truth)
        _written_keys()

    def after_tick(self, world: World) -> None:
        """Record the tick that just ran."""
        self.ticks += 1
        if self.first_motion_unix_s is None and world.robot.command != (0.0, 0.0):
            self.first_motion_unix_s = time.time()  # the wall clock, for benchmarks/mission.py
        now, bb, recorder = world.time_s, self.bb, self.recorder
        changed = _status_changes(self.snapshot, self.nodes)
        for node in changed:
            recorder.event(now, "status", behaviour=node.name, status=node.status.name,
                           message=node.feedback_message)
        if self.snapshot.changed:
            recorder.event(now, "tick", tick=self.ticks,
                           visited=[self.nodes[i].name for i in self.snapshot.visited])
        for fault in world.fault_log[self.faults_logged:]:
            recorder.event(now, "fault", **fault)  # ground truth: the executive never sees it
        self.faults_logged = len(world.fault_log)
        written = _written_keys()
        for key, value in written.items():
            recorder.event(now, "blackboard", key=key, value=_summarise(value))
        path = written.get(keys.PATH)
        if path is not None:
            recorder.event(now, "path", xy=np.round(np.asarray(path), 3).tolist())
        self.phases.update(now)
        self._score_pick(world)
        self._delivery_picture(world)
        frame = bb.get(keys.CAMERA)
        if frame is not None:
            reference = _get(bb, keys.REFERENCE)
            threshold = (1.0 if reference is None
                         else threshold_of(reference, self.options.tree.match))
            recorder.frame(now, frame.rgb, bb.get(keys.CANDIDATES), threshold,
                           _get(bb, keys.TRACK))
        recorder.pose(now, self.ticks, bb.get(keys.POSE), world.robot_pose(),
                      getattr(self.stack.localiser.filter, "particles", None))
        snapshots = self.options.snapshots
        if snapshots == "every" or (snapshots == "change" and changed):
            self.echo(f"--- tick {self.ticks}, t={now:.1f} s" + (
                f", changed: {', '.join(written)}" if written else ""))
            self.echo(_snapshot(self.root, self.options.unicode, self.snapshot))

    def _delivery_picture(self, world: World) -> None:
        """Every ``DELIVERY_FRAME_EVERY`` ticks of a delivery, a picture from outside."""
        if self.ticks % DELIVERY_FRAME_EVERY:
            return
        phase = next((name for name in DELIVERY_PHASES if (node := self.phases.nodes.get(name))
                      is not None and node.status == Status.RUNNING), None)
        if phase is None:
            return
        frame = self.bb.get(keys.CAMERA)
        camera = frame.rgb if frame is not None else world.robot.render()[0]
        self.recorder.delivery_frame(world.time_s, world.watch(), camera, phase)

    def _score_pick(self, world: World) -> None:
        """Score the reach as the pick begins (the robot then goes on), and what it picked."""
        pick = self.phases.nodes.get("Pick")
        if pick is None:
            return
        if pick.status == Status.RUNNING and self.at_reach is None:
            self.at_reach = score_against_ground_truth(world, self.options.scenario.expect_target)
            self.driven_at_reach_m = world.path_length_m
        if pick.status in (Status.SUCCESS, Status.FAILURE) and not self.picked:
            self.picked.append(world.held_index())


def _summary(bb: py_trees.blackboard.Client, world: World, options: FetchOptions,
             record: _TickRecord) -> dict[str, Any]:
    """The run's summary, scored against the world's ground truth."""
    scenario = options.scenario
    outcome = bb.get(keys.OUTCOME)
    reached, chosen, distances = (record.at_reach or
                                  score_against_ground_truth(world, scenario.expect_target))
    match = _get(bb, keys.MATCH)
    summary = {
        "outcome": outcome.kind if outcome else "failed",
        "reason": outcome.reason if outcome else "the tree ended without an outcome",
        "room": _get(bb, keys.ROOM),
        "description": _get(bb, keys.DESCRIPTION),
        "text": _get(bb, keys.TEXT),
        "target_reached": reached,
        "chosen_object": chosen,
        "expected_target": scenario.expect_target if scenario.expect_target != -1 else None,
        "match_score": round(match.candidate.score, 4) if match else None,
        "sim_time_s": round(world.time_s, 2),
        "wall_time_s": None,
        "ticks": record.ticks,
        "phases": record.phases.table(),
        "objects": distances,
        "scenario": scenario.name,
        "seed": scenario.seed,
        "detector": options.tree.detector,
        "first_motion_unix_s": record.first_motion_unix_s,
        "pose_error_max_m": (None if record.recorder.pose_error_max_m is None
                             else round(record.recorder.pose_error_max_m, 3)),
    }
    on = _get(bb, keys.SUPPORT)
    claimed = on.xy if on is not None else match.position_xy if match is not None else None
    summary |= path_efficiency(world, summary, record.driven_at_reach_m) | {
        "claimed_object": claimed_object(world, claimed)}
    if options.tree.deliver:
        summary |= delivery_scores(world, summary, record.picked[0] if record.picked else None)
    return summary


def _open_view(options: FetchOptions, recorder: RunRecorder) -> Any:
    """The live web view of this run, if asked for (executive.view)."""
    if options.view_port is None:
        return None
    from executive.view import ImageListFrames, ViewApp, ViewServer

    server = ViewServer(ViewApp(options.out_dir, ImageListFrames(recorder.frames), live=True),
                        options.view_port)
    if options.on_view is not None:
        options.on_view(server.url)
    return server


def _get(bb: py_trees.blackboard.Client, key: str) -> Any:
    try:
        return bb.get(key)
    except KeyError:
        return None


def _world_config(gui: bool):  # type: ignore[no-untyped-def]
    from sim_world.config import WorldConfig

    return dataclasses.replace(WorldConfig(), gui=gui)


class _PhaseClock:
    """Simulated and wall time spent in each top-level phase, summed over its runs.

    A phase may run more than once (the search and the approach, when the approach loses
    its object); its status is its last run's. ``lines`` is told as phases start and end.
    """

    def __init__(self, root: py_trees.behaviour.Behaviour, lines: PhaseLines | None) -> None:
        self.nodes = {b.name: b for b in root.iterate() if b.name in PHASES}
        self.lines = lines
        self.started: dict[str, tuple[float, float]] = {}
        self.done: dict[str, dict[str, float | str]] = {}
        self.tick_s: dict[str, list[float]] = {}

    def tick_took(self, wall_s: float, phases: set[str]) -> None:
        """A tick's wall time (tree, records and physics), counted in each of ``phases``."""
        for name in phases:
            self.tick_s.setdefault(name, []).append(wall_s)

    def update(self, now_s: float) -> None:
        wall = time.perf_counter()
        for name, node in self.nodes.items():
            status = node.status
            if status == Status.RUNNING and name not in self.started:
                self.started[name] = (now_s, wall)
                if self.lines is not None:
                    self.lines.started(name)
            elif status in (Status.SUCCESS, Status.FAILURE) and (
                    name in self.started or name not in self.done):
                t0, w0 = self.started.pop(name, (now_s, wall))
                row = self.done.setdefault(name, {"sim_s": 0.0, "wall_s": 0.0, "runs": 0})
                row["sim_s"] = round(float(row["sim_s"]) + now_s - t0, 2)
                row["wall_s"] = round(float(row["wall_s"]) + wall - w0, 2)
                row["runs"] = int(row["runs"]) + 1
                row["status"] = status.name
                if self.lines is not None:
                    self.lines.ended(name, status.name, now_s - t0, wall - w0)

    def table(self) -> dict[str, dict[str, float | str]]:
        """Per phase: sim_s, wall_s, runs, status, and tick_ms_p50 / tick_ms_p95."""
        out = {name: dict(row) for name, row in self.done.items()}
        for name, row in out.items():
            if self.tick_s.get(name):
                p50, p95 = np.percentile(np.asarray(self.tick_s[name]) * 1000.0, [50, 95])
                row["tick_ms_p50"], row["tick_ms_p95"] = round(float(p50), 1), round(float(p95), 1)
        return out
