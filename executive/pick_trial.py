"""One pick in a bare scene, for the pick benchmark and the simulator's pick tests.

A single fruit lies in the default house, on the kitchen floor or near an edge of one of its
tables, at random from the seed; the robot stands where a reach would have left it (within reach,
facing it, give or take ten degrees); then the fetch tree's own Pick subtree runs on the
robot's sensors alone. The one piece of ground truth it is given is the fruit's box in the
first frame, the hand-off the approach's tracker would make (the detector is measured
elsewhere); the result is scored by ground truth: which fruit the cup holds at the end.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from behaviours import keys
from behaviours.sensors import Camera2BB, Odometry2BB, Scan2BB
from executive.tree import TreeConfig, pick, supports_of
from perception.proposals import Box
from perception.support import OnSupport
from perception.tracker import Tracker
from sim_world.config import WorldConfig
from sim_world.fruit import VARIANTS
from sim_world.house import DEFAULT_HOUSE
from sim_world.interface import Frame, LaserScan
from sim_world.scenario import Scenario, ScenarioError, scenario_from_dict
from sim_world.world import World

STAND_OFF_M = 0.19
"""A robot at a table stands this far out of its outline (its radius and a margin)."""


@dataclass(frozen=True)
class PickResult:
    """How one pick went.

    Attributes:
        kind: The fruit's kind.
        support: ``floor`` or ``table``.
        picked: The cup holds the fruit at the end (ground truth).
        outcome: The subtree's status, and its failure's reason if it failed.
        sim_s: Simulated seconds the pick took.
        wall_s: Wall seconds the pick took (the scene's build not included).
    """

    kind: str
    support: str
    picked: bool
    outcome: str
    sim_s: float
    wall_s: float


class _HandedOver:
    """The followed fruit: the robot's own tracker, started on the first frame's true box.

    That box is the hand-off the approach would make (see the module docstring).
    """

    def __init__(self, world: World) -> None:
        self.world, self.tracker, self.started, self.sighting = world, Tracker(), False, None

    def follow(self, frame: Frame, scan: LaserScan) -> Box | None:
        if self.started:
            return self.tracker.update(frame.rgb)
        boxes = self.world.fruit_boxes()[1]
        if 0 not in boxes:
            return None
        self.tracker.start(frame.rgb, Box(*boxes[0]))
        self.started = True
        return Box(*boxes[0])

    def refind(self, frame: Frame, scan: LaserScan) -> Box | None:
        return None  # no detector in a bare scene: a fruit the tracker lost stays lost


def _scene(kind: str, support: str, seed: int) -> Scenario | None:
    """A fruit on the kitchen floor at random, or on a table near one of its edges."""
    rng = np.random.default_rng([seed, 11])
    variant = str(rng.choice(VARIANTS[kind]))
    obj: dict[str, Any] = {"kind": kind, "variant": variant, "room": "kitchen",
                           "support": support}
    if support == "table":
        tables = [f for f in DEFAULT_HOUSE.furniture if f.is_support]
        table = tables[int(rng.integers(len(tables)))]
        b = table.footprint
        inset = rng.uniform(0.06, 0.2)
        along = rng.uniform(0.08, 0.92)
        x, y = ((b.x_min_m + inset, b.y_min_m + along * (b.y_max_m - b.y_min_m))
                if rng.random() < 0.5 else
                (b.x_min_m + along * (b.x_max_m - b.x_min_m), b.y_min_m + inset))
        obj |= {"room": table.room, "position": [float(x), float(y)]}
    try:
        return scenario_from_dict({
            "name": f"pick-{kind}-{support}", "seed": seed, "objects": [obj],
            "command": {"text": f"get me the {kind} from the {obj['room']}"},
            "expect": {"target": 0}})
    except ScenarioError:
        return None  # the point drawn lies too near a wall: no trial on this seed


def _stand(world: World, rng: np.random.Generator) -> bool:
    """Put the robot where a reach would leave it; False where no such pose is free."""
    obj = world.objects[0].placed
    fx, fy = obj.x_m, obj.y_m
    if obj.support == "floor":
        for _ in range(50):
            away, d = rng.uniform(-math.pi, math.pi), rng.uniform(0.34, 0.48)
            x, y = fx - d * math.cos(away), fy - d * math.sin(away)
            if world.free_for_robot(x, y):
                world.set_robot_pose(x, y, away + math.radians(rng.uniform(-10, 10)))
                return True
        return False
    table = next(s for s in supports_of(world.layout) if s.name == obj.support_name)
    x0, y0, x1, y1 = table.bounds
    sides = [(x0 - STAND_OFF_M, fy), (x1 + STAND_OFF_M, fy), (fx, y0 - STAND_OFF_M),
             (fx, y1 + STAND_OFF_M)]
    # The base's own radius: it stands at the table's edge, its top over the base.
    near = [s for s in sides if math.dist(s, (fx, fy)) <= 0.44
            and world.layout.obstacle_clearance_m(*s) >= STAND_OFF_M - 0.005]
    if not near:
        return False
    x, y = near[int(rng.integers(len(near)))]
    world.set_robot_pose(x, y, math.atan2(fy - y, fx - x) + math.radians(rng.uniform(-8, 8)))
    return True


def _reason(subtree: py_trees.behaviour.Behaviour, bb: Any) -> str:
    """``: why`` the subtree failed (its outcome's reason, else its failed step's), or ''."""
    outcome = bb.get(keys.OUTCOME) if bb.exists(keys.OUTCOME) else None
    if outcome is not None:
        return f": {outcome.reason}"
    failed = [b for b in subtree.iterate() if b.status == Status.FAILURE and not b.children]
    return f": {failed[0].name}: {failed[0].feedback_message}" if failed else ""


def pick_trial(kind: str, support: str, seed: int, limit_s: float = 90.0) -> PickResult | None:
    """One pick of a ``kind`` on the ``support``; None where the seed's scene has no stand.

    Raises:
        ValueError: For a kind that is no fruit's, or a support other than floor and table.
    """
    if kind not in VARIANTS or support not in ("floor", "table"):
        raise ValueError(f"pick_trial({kind!r}, {support!r}): kinds {', '.join(VARIANTS)}; "
                         "supports floor, table")
    scenario = _scene(kind, support, seed)
    if scenario is None:
        return None
    with World(scenario, WorldConfig()) as world:
        if not _stand(world, np.random.default_rng([seed, 12])):
            return None
        world.step_seconds(0.5)
        config = TreeConfig()
        py_trees.blackboard.Blackboard.clear()  # before the behaviours set their defaults
        subtree = pick(config)
        root = py_trees.composites.Parallel(
            "PickTrial", policy=py_trees.common.ParallelPolicy.SuccessOnSelected(
                [subtree], synchronise=False),
            children=[py_trees.composites.Sequence("Sensors2BB", memory=False, children=[
                Camera2BB(), Scan2BB(), Odometry2BB()]), subtree])
        bb = py_trees.blackboard.Client(name="pick_trial")
        for key in (keys.TRACK, keys.SUPPORT, keys.KIND):
            bb.register_key(key, access=py_trees.common.Access.WRITE)
        bb.register_key(keys.OUTCOME, access=py_trees.common.Access.READ)
        placed = world.objects[0].placed
        table = next((s for s in supports_of(world.layout) if s.name == placed.support_name),
                     None)
        bb.set(keys.TRACK, _HandedOver(world))
        bb.set(keys.SUPPORT, None if table is None else OnSupport(table, (placed.x_m,
                                                                          placed.y_m)))
        bb.set(keys.KIND, kind)
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup(robot=world.robot)
        t0, wall0 = world.time_s, time.perf_counter()
        steps = round(world.config.physics_hz / config.control_hz)
        while root.status not in (Status.SUCCESS, Status.FAILURE) and (
                world.time_s - t0 < limit_s):
            tree.tick()
            world.step(steps)
        status = subtree.status.name + _reason(subtree, bb)
        result = PickResult(kind, support, world.held_index() == 0, status,
                            round(world.time_s - t0, 2), round(time.perf_counter() - wall0, 3))
        tree.shutdown()
        return result
