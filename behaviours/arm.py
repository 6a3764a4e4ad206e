"""The arm's behaviours: locate the fruit, move the cup, a guarded descent, hold, let go.

Thin wrappers of :mod:`navigation.grasp` (the moves) and :mod:`perception.locate` (where the
fruit is) over an :class:`sim_world.interface.ArmedRobot`. Each move sets one target a tick
and polls the arm's own sensors: its encoders (where the cup is, whether it still moves), the
cup's contact switch and its vacuum sensor. Nothing here knows where the fruit truly is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from py_trees.common import Access, Status

from behaviours import keys
from behaviours.approach import ApproachConfig, _Approaching
from behaviours.sensors import _RobotBehaviour
from navigation.grasp import GraspConfig, Point, lowest_m, straight
from perception.locate import (
    GraspPoint,
    LocateConfig,
    locate_by_laser,
    locate_in_depth,
    surface_in_depth,
)
from perception.support import OnSupport
from sim_world.interface import ArmedRobot, ArmState

LASER_RADIUS_M = {"apple": 0.037, "orange": 0.04, "banana": 0.016}
"""From where the laser cuts a fruit of the kind to its middle (its radius at the lidar)."""

RAISED_M = 0.1
"""A surface the depth camera shows this high under a fruit is a table's top, not the floor."""

Target = Callable[[Any, ArmState], Point]
"""Gives a move's end from the blackboard client and where the arm is."""


@dataclass(frozen=True)
class Hold:
    """Where the cup sealed on the fruit.

    Attributes:
        touch_m: The cup's face at the touch, base frame.
        height_m: How far that was above what the fruit lay on (how tall it stood).
    """

    touch_m: Point
    height_m: float


class _ArmBehaviour(_RobotBehaviour):
    """A behaviour that needs the robot's arm (``setup(robot=...)`` with an ArmedRobot)."""

    def setup(self, **kwargs: Any) -> None:
        """Take the robot handle.

        Raises:
            KeyError: If no ``robot`` is given, or it has no arm.
        """
        super().setup(**kwargs)
        if not isinstance(self.robot, ArmedRobot):
            raise KeyError(f"{self.name}: setup needs robot=<an ArmedRobot>, a robot with an arm")

    @property
    def arm(self) -> ArmedRobot:
        robot = self._robot
        assert isinstance(robot, ArmedRobot)
        return robot


class ArmMove(_ArmBehaviour):
    """Move the cup to a target (``target(bb, state)``), straight in steps or in one go.

    Args:
        target: Where to (base frame, metres).
        straight_line: Step along the straight line a tick at a time (else: one command,
            the joints' own way, for the moves between the stowed and the ready pose).
        reads: Blackboard keys ``target`` reads.
        config: The step length.
        tolerance_m: SUCCESS with the cup this near and the joints still.
        limit_ticks: FAILURE after this many ticks.
        at_least_m: A straight move whose line leaves the arm's reach ends where it leaves
            it, if that is this far along or more (a lift as high as the arm goes); None:
            FAILURE where the line leaves it.

    Blackboard variables:
        ``reads`` [r]
    """

    def __init__(self, name: str, target: Target, straight_line: bool = True,
                 reads: tuple[str, ...] = (), config: GraspConfig | None = None,
                 tolerance_m: float = 0.015, limit_ticks: int = 120,
                 at_least_m: float | None = None) -> None:
        super().__init__(name)
        self.target, self.straight_line = target, straight_line
        self.config = config or GraspConfig()
        self.tolerance_m, self.limit_ticks = tolerance_m, limit_ticks
        self.at_least_m = at_least_m
        self.start: Point | None = None
        self.last: Point | None = None
        for key in reads:
            self.bb.register_key(key, access=Access.READ)
        self.goal: Point | None = None
        self.waypoints: list[Point] = []
        self.ticks = 0

    def initialise(self) -> None:
        """Take the target and cut the way there."""
        state = self.arm.arm_state()
        self.goal = self.target(self.bb, state)
        self.start, self.last = state.tip_m, None
        self.waypoints = (straight(state.tip_m, self.goal, self.config.step_m)
                          if self.straight_line else [self.goal])
        self.ticks = 0

    def update(self) -> Status:
        """RUNNING on the way; SUCCESS there; FAILURE out of reach or too slow."""
        assert self.goal is not None and self.start is not None
        self.ticks += 1
        if self.waypoints:
            point = self.waypoints.pop(0)
            if self.arm.arm_to(*point):
                self.last = point
            elif (self.at_least_m is not None and self.last is not None
                  and math.dist(self.start, self.last) >= self.at_least_m):
                self.goal, self.waypoints = self.last, []  # as far as the arm reaches
            else:
                self.feedback_message = f"out of the arm's reach: {_fmt(point)}"
                return Status.FAILURE
        state = self.arm.arm_state()
        miss = math.dist(state.tip_m, self.goal)
        if not self.waypoints and miss <= self.tolerance_m and not state.moving:
            self.feedback_message = f"at {_fmt(self.goal)}"
            return Status.SUCCESS
        if self.ticks >= self.limit_ticks:
            self.feedback_message = f"did not get to {_fmt(self.goal)} ({miss:.3f} m off)"
            return Status.FAILURE
        self.feedback_message = f"{miss:.2f} m to {_fmt(self.goal)}"
        return Status.RUNNING


class StowArm(_ArmBehaviour):
    """Fold the arm back over the tray; SUCCESS once its joints stand still."""

    def __init__(self, name: str = "StowArm") -> None:
        super().__init__(name)
        self.ticks = 0

    def initialise(self) -> None:
        """Command the fold."""
        self.arm.arm_stow()
        self.ticks = 0

    def update(self) -> Status:
        """RUNNING while it folds."""
        self.ticks += 1
        if self.ticks >= 3 and not self.arm.arm_state().moving:
            self.feedback_message = "stowed"
            return Status.SUCCESS
        self.feedback_message = "folding"
        return Status.RUNNING


class LocateFruit(_Approaching):
    """Where to put the cup on the followed fruit: by the depth camera, else by the laser.

    The tracked box in this frame (``FollowedObject``) gives the depth pixels; the map's
    table it stands on (``/approach/support``) is the surface beneath, or, where the reach
    found it on the floor, the surface the depth shows round it (a table the reach missed).
    A floor fruit too near for the camera's view is found by the laser, where it cuts the
    fruit; a table fruit too near (below the view) by backing off slowly until it is in view.

    Blackboard variables:
        /approach/support [r], /mission/kind [r]
        /arm/grasp [w]: the GraspPoint; the rest as _Approaching.
    """

    back_off_m = 0.2
    back_off_mps = 0.08

    def __init__(self, config: ApproachConfig | None = None,
                 locate: LocateConfig | None = None, name: str = "LocateFruit") -> None:
        super().__init__(config, name)
        self.locate = locate or LocateConfig()
        self.start_xy: tuple[float, float] = (0.0, 0.0)
        for key in (keys.SUPPORT, keys.KIND):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.GRASP, access=Access.WRITE)
        self.bb.set(keys.GRASP, None, overwrite=False)
        self.waited = 0

    def initialise(self) -> None:
        """Wait for a fresh frame."""
        self.waited = 0
        self.start_xy = self._odometry()[:2]
        self.bb.set(keys.GRASP, None)

    def _back_off(self) -> Status:
        """Back away slowly until the fruit comes into view, up to ``back_off_m``."""
        x, y, _ = self._odometry()
        if math.dist((x, y), self.start_xy) >= self.back_off_m:
            self._drive(0.0, 0.0)
            self.feedback_message = "cannot tell where the fruit is (not in view, no laser cut)"
            return Status.FAILURE
        self._drive(-self.back_off_mps, 0.0)
        self.feedback_message = "backing off to see it"
        return Status.RUNNING

    def update(self) -> Status:
        """SUCCESS with a grasp point; FAILURE where neither sensor finds the fruit."""
        frame = self._frame()
        self.waited += 1
        if frame is None or self.waited < 2:  # the frame asked for now comes next tick
            return Status.RUNNING if self.waited < 6 else Status.FAILURE
        scan = self.bb.get(keys.SCAN)
        on: OnSupport | None = self.bb.get(keys.SUPPORT)
        below = on.support.height_m if on is not None else 0.0
        box = self.track.follow(frame, scan) or self.track.refind(frame, scan)
        grasp: GraspPoint | None = None
        if box is not None and frame.depth_m is not None:
            if on is None:  # the floor, the reach said; the depth may show a table round it
                surface = surface_in_depth(frame.depth_m, box, frame.intrinsics,
                                           self.config.mount, self.locate)
                below = surface if surface is not None and surface > RAISED_M else 0.0
            grasp = locate_in_depth(frame.depth_m, box, frame.intrinsics, self.config.mount,
                                    below, self.locate)
        if grasp is None and below == 0.0:
            kind = str(self.bb.get(keys.KIND)) if self.bb.exists(keys.KIND) else ""
            grasp = locate_by_laser(scan.ranges_m, scan.angles_rad, self.config.mount,
                                    self.locate, LASER_RADIUS_M.get(kind))
        if grasp is None:
            return self._back_off()
        self._drive(0.0, 0.0)
        self.bb.set(keys.GRASP, grasp)
        how = "laser" if grasp.top_m is None else f"depth, top at {grasp.top_m:.2f} m"
        self.feedback_message = f"at {grasp.x_m:.2f}, {grasp.y_m:+.2f} m ({how})"
        return Status.SUCCESS


class Descend(_ArmBehaviour):
    """The guarded descent: suction on, down a step a tick until the cup touches something.

    Blackboard variables:
        /arm/grasp [r]
        /arm/hold [w]: where it touched (the seal is checked after the lift).
    """

    def __init__(self, config: GraspConfig | None = None, name: str = "Descend") -> None:
        super().__init__(name)
        self.config = config or GraspConfig()
        self.bb.register_key(keys.GRASP, access=Access.READ)
        self.bb.register_key(keys.HOLD, access=Access.WRITE)
        self.bb.set(keys.HOLD, None, overwrite=False)
        self.z_m = 0.0
        self.low_m = 0.0

    def initialise(self) -> None:
        """Suction on; start from where the cup is."""
        grasp: GraspPoint = self.bb.get(keys.GRASP)
        self.arm.suction(True)
        self.z_m = self.arm.arm_state().tip_m[2]
        self.low_m = lowest_m(grasp.top_m, grasp.below_m, self.config)

    def update(self) -> Status:
        """SUCCESS on a touch; FAILURE down to the lowest with none."""
        grasp: GraspPoint = self.bb.get(keys.GRASP)
        state = self.arm.arm_state()
        if state.touching:
            self.bb.set(keys.HOLD, Hold(state.tip_m, state.tip_m[2] - grasp.below_m))
            self.feedback_message = f"touched at {state.tip_m[2]:.3f} m"
            return Status.SUCCESS
        if self.z_m <= self.low_m and not state.moving:
            self.feedback_message = f"touched nothing down to {self.low_m:.3f} m"
            return Status.FAILURE
        self.z_m = max(self.low_m, self.z_m - self.config.step_m / 2)
        if not self.arm.arm_to(grasp.x_m, grasp.y_m, self.z_m):
            self.feedback_message = f"out of the arm's reach at {self.z_m:.3f} m"
            return Status.FAILURE
        self.feedback_message = f"down to {self.z_m:.3f} m"
        return Status.RUNNING


class CheckHeld(_ArmBehaviour):
    """SUCCESS while the vacuum sensor reads a seal; else suction off, FAILURE (``why``)."""

    held = Status.SUCCESS

    def __init__(self, why: str = "nothing held after the touch", name: str = "CheckHeld"
                 ) -> None:
        super().__init__(name)
        self.why = why

    def update(self) -> Status:
        """See the class docstring."""
        if self.arm.arm_state().holding:
            self.feedback_message = "holding it"
            return self.held
        self.arm.suction(False)
        self.feedback_message = self.why
        return Status.FAILURE


class KeepHolding(CheckHeld):
    """RUNNING while the vacuum sensor reads a seal; FAILURE (suction off, ``why``) once lost.

    Beside a move that carries the fruit, in a parallel: a drop stops the move at once.
    """

    held = Status.RUNNING

    def __init__(self, why: str = "dropped it", name: str = "KeepHolding") -> None:
        super().__init__(why, name)


class Release(_ArmBehaviour):
    """Suction off; SUCCESS once the vacuum sensor reads no seal."""

    def __init__(self, name: str = "Release") -> None:
        super().__init__(name)
        self.ticks = 0

    def initialise(self) -> None:
        """Let go."""
        self.arm.suction(False)
        self.ticks = 0

    def update(self) -> Status:
        """RUNNING until the seal is gone; FAILURE if it stays."""
        self.ticks += 1
        if not self.arm.arm_state().holding:
            self.feedback_message = "let go"
            return Status.SUCCESS
        self.feedback_message = "still holding"
        return Status.RUNNING if self.ticks < 10 else Status.FAILURE


def _fmt(point: Point) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in point) + ") m"
