"""Going somewhere: sample a goal (Algorithm 1), plan with A*, follow the path.

The planner service (``/services/planner``) is the navigation stack: ``costmap``,
``smoothed_path(start_xy, goal_xy)`` and the follower settings. FollowPath drives the robot
with pure pursuit on the localiser's pose and stops the wheels whenever it stops running.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.sensors import _DrivingBehaviour
from navigation.astar import PlanError
from navigation.goal_sampling import GoalSamplingError, sample_goal
from navigation.particle_filter import SensorModel
from navigation.pure_pursuit import FollowStatus, PurePursuit
from sim_world.interface import LaserScan

GoalSource = Callable[[Any], tuple[float, float]]
"""Gives a goal (x, y) from the blackboard client (e.g. the commanded room's stored goal)."""
Radius = float | Callable[[Any], float]
"""A disc's radius in metres, or where it comes from (called with the blackboard client)."""


class SampleGoal(py_trees.behaviour.Behaviour):
    """Algorithm 1: a random reachable free goal near a stored coordinate.

    Args:
        desired: Where the stored coordinate comes from (called with the blackboard client).
        radius_m: Radius of the disc the goal is drawn from.
        reads: Blackboard keys ``desired`` and ``radius_m`` read besides /mission/room.

    Blackboard variables:
        /localisation/pose [r]
        /services/planner [r]: the navigation stack (its cost map).
        /navigation/goal_desired [w], /navigation/goal_adjusted [w]
    """

    def __init__(self, desired: GoalSource, radius_m: Radius = 0.5,
                 reads: tuple[str, ...] = (), name: str = "SampleGoal") -> None:
        super().__init__(name)
        self.desired = desired
        self.radius_m = radius_m
        self.rng = np.random.default_rng(0)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.POSE, keys.PLANNER, keys.ROOM, *reads):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.GOAL_DESIRED, access=Access.WRITE)
        self.bb.register_key(keys.GOAL_ADJUSTED, access=Access.WRITE)
        self.bb.set(keys.GOAL_DESIRED, None, overwrite=False)
        self.bb.set(keys.GOAL_ADJUSTED, None, overwrite=False)

    def setup(self, **kwargs: Any) -> None:
        """Take the mission's random generator (``rng=``), if given."""
        if "rng" in kwargs:
            self.rng = kwargs["rng"]

    def update(self) -> Status:
        """SUCCESS with a goal; FAILURE if none is reachable."""
        desired = self.desired(self.bb)
        radius_m = self.radius_m(self.bb) if callable(self.radius_m) else self.radius_m
        pose = self.bb.get(keys.POSE)
        try:
            goal = sample_goal(desired, self.bb.get(keys.PLANNER).costmap, self.rng,
                               radius_m, reachable_from_xy_m=(float(pose[0]),
                                                                   float(pose[1])))
        except GoalSamplingError as e:
            self.feedback_message = str(e)
            return Status.FAILURE
        self.bb.set(keys.GOAL_DESIRED, desired)
        self.bb.set(keys.GOAL_ADJUSTED, goal)
        self.feedback_message = f"goal ({goal[0]:.2f}, {goal[1]:.2f}) near ({desired[0]:.2f}, " \
                                f"{desired[1]:.2f})"
        return Status.SUCCESS


class PlanPath(py_trees.behaviour.Behaviour):
    """A* (then any-angle smoothing) from the estimated pose to the adjusted goal.

    Blackboard variables:
        /localisation/pose [r], /navigation/goal_adjusted [r]
        /services/planner [r]
        /navigation/path [w]: (M, 2) points, or None when there is no path.
    """

    def __init__(self, name: str = "PlanPath") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.POSE, keys.GOAL_ADJUSTED, keys.PLANNER):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.PATH, access=Access.WRITE)
        self.bb.set(keys.PATH, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with a path; FAILURE if the planner finds none or cannot start.

        A pose estimate inside an obstacle (a lost localiser, cells the laser marked round
        the robot) is a FAILURE with the planner's reason, as no path is.
        """
        pose, goal = self.bb.get(keys.POSE), self.bb.get(keys.GOAL_ADJUSTED)
        try:
            points = self.bb.get(keys.PLANNER).smoothed_path((float(pose[0]), float(pose[1])),
                                                              goal)
        except PlanError as e:
            self.bb.set(keys.PATH, None)
            self.feedback_message = f"no path: {e}"
            return Status.FAILURE
        self.bb.set(keys.PATH, points)
        if points is None:
            self.feedback_message = f"no path to ({goal[0]:.2f}, {goal[1]:.2f})"
            return Status.FAILURE
        length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        self.feedback_message = f"{len(points)} waypoints, {length:.1f} m"
        return Status.SUCCESS


def _lidar_pose(pose: Any, forward_m: float) -> tuple[float, float, float]:
    """The lidar's map-frame (x, y, yaw) from the robot's pose; it sits ``forward_m`` ahead."""
    x, y, yaw = (float(v) for v in pose[:3])
    return x + forward_m * math.cos(yaw), y + forward_m * math.sin(yaw), yaw


class MarkObstacles(py_trees.behaviour.Behaviour):
    """Folds each scan into the planner's obstacle layer, on the pose estimate (every tick).

    Args:
        lidar_forward_m: The lidar's offset ahead of the robot's centre.

    Blackboard variables:
        /localisation/pose [r], /sensors/scan [r]
        /services/planner [r]: the navigation stack (``observe``).
    """

    def __init__(self, lidar_forward_m: float = SensorModel().lidar_offset_m[0],
                 name: str = "MarkObstacles") -> None:
        super().__init__(name)
        self.lidar_forward_m = lidar_forward_m
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.POSE, keys.SCAN, keys.PLANNER):
            self.bb.register_key(key, access=Access.READ)

    def update(self) -> Status:
        """SUCCESS always: a scan that does not fit the map marks nothing, which is no fault."""
        planner = self.bb.get(keys.PLANNER)
        scan = self.bb.get(keys.SCAN)
        if scan is None or not hasattr(planner, "observe"):
            return Status.SUCCESS
        lidar = _lidar_pose(self.bb.get(keys.POSE), self.lidar_forward_m)
        changed = planner.observe(lidar, scan.ranges_m, scan.angles_rad)
        self.feedback_message = (f"{planner.marked} cells marked" + (", changed" if changed
                                                                     else ""))
        return Status.SUCCESS


class FollowPath(_DrivingBehaviour):
    """Pure pursuit along the planned path on the localiser's pose.

    When the obstacle layer changes and the rest of the path crosses what it marked, the
    path is planned again from where the robot is to the same goal; FAILURE when no route is
    left (the retry samples another goal on the same cost map). When the way stays blocked
    all the same, the laser returns close ahead are marked before it fails.

    Args:
        dt_s: Control period (the tick period).
        blocked_limit_s: FAILURE after the way has been blocked this long.
        mark_within_m: Laser returns nearer than this, within ``mark_half_angle_rad`` of
            ahead, are marked as obstacles when blocked.
        mark_half_angle_rad: See ``mark_within_m``.
        lidar_forward_m: The lidar's offset ahead of the robot's centre (default: the
            localiser's sensor model's).

    Blackboard variables:
        /navigation/path [r], /localisation/pose [r], /sensors/scan [r]
        /services/planner [r]: its follower settings; obstacles are marked on it.
    """

    def __init__(self, dt_s: float = 0.1, blocked_limit_s: float = 3.0,
                 mark_within_m: float = 0.8, mark_half_angle_rad: float = math.radians(60),
                 lidar_forward_m: float = SensorModel().lidar_offset_m[0],
                 name: str = "FollowPath") -> None:
        super().__init__(name)
        self.dt_s = dt_s
        self.blocked_limit_s = blocked_limit_s
        self.mark_within_m = mark_within_m
        self.mark_half_angle_rad = mark_half_angle_rad
        self.lidar_forward_m = lidar_forward_m
        for key in (keys.POSE, keys.SCAN, keys.PLANNER):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.PATH, access=Access.WRITE)
        self.follower: PurePursuit | None = None
        self.blocked_s = 0.0
        self.revision = 0
        self.replans = 0

    def initialise(self) -> None:
        """Start following the current path."""
        path = self.bb.get(keys.PATH)
        planner = self.bb.get(keys.PLANNER)
        self.follower = None if path is None else PurePursuit(path, planner.follower)
        self.blocked_s = 0.0
        self.revision = getattr(planner, "revision", 0)
        self.replans = 0

    def _replan_if_crossed(self, pose: np.ndarray) -> str | None:
        """Plan again when the obstacle layer marked something on the rest of the path.

        Returns why no route is left, or None (the path is clear, or was planned again).
        """
        planner = self.bb.get(keys.PLANNER)
        revision = getattr(planner, "revision", 0)
        if revision == self.revision:
            return None
        self.revision = revision
        path, here = self.bb.get(keys.PATH), (float(pose[0]), float(pose[1]))
        if path is None or not planner.blocked_ahead(path, here):
            return None
        goal = (float(path[-1][0]), float(path[-1][1]))
        try:
            points = planner.smoothed_path(here, goal)
        except PlanError as e:
            return f"no route to ({goal[0]:.2f}, {goal[1]:.2f}): {e}"
        if points is None:
            return (f"no route to ({goal[0]:.2f}, {goal[1]:.2f}) round the obstacles the laser "
                    f"found ({planner.marked} cells)")
        self.bb.set(keys.PATH, points)
        self.follower = PurePursuit(points, planner.follower)
        self.replans += 1
        return None

    def update(self) -> Status:
        """RUNNING while driving; SUCCESS on arrival; FAILURE if blocked or pathless."""
        if self.follower is None:
            self.feedback_message = "no path to follow"
            return Status.FAILURE
        pose, scan = self.bb.get(keys.POSE), self.bb.get(keys.SCAN)
        no_route = self._replan_if_crossed(pose)
        if no_route is not None:
            self._drive(0.0, 0.0)
            self.feedback_message = no_route
            return Status.FAILURE
        v, w = self.follower.step((float(pose[0]), float(pose[1]), float(pose[2])), self.dt_s,
                                  scan.ranges_m, scan.angles_rad)
        status = self.follower.status
        if status is FollowStatus.ARRIVED:
            self._drive(0.0, 0.0)
            self.feedback_message = "arrived"
            return Status.SUCCESS
        if status is FollowStatus.BLOCKED:
            self.blocked_s += self.dt_s
            if self.blocked_s >= self.blocked_limit_s:
                self._drive(0.0, 0.0)
                marked = self._mark_what_blocks(pose, scan)
                self.feedback_message = (f"blocked for {self.blocked_s:.1f} s; {marked} cells "
                                         "marked for the next plan")
                return Status.FAILURE
        else:
            self.blocked_s = 0.0
        self._drive(v, w)
        self.feedback_message = (f"{self.follower.remaining_m:.1f} m to go, v {v:.2f} m/s, "
                                 f"w {math.degrees(w):.0f} deg/s"
                                 + (f", replanned {self.replans}x" if self.replans else ""))
        return Status.RUNNING

    def _mark_what_blocks(self, pose: np.ndarray, scan: LaserScan) -> int:
        """Mark the close laser returns ahead on the planner's cost map; how many cells."""
        planner = self.bb.get(keys.PLANNER)
        if not hasattr(planner, "mark_obstacles"):
            return 0
        angles, ranges = scan.angles_rad, scan.ranges_m
        near = (ranges < self.mark_within_m) & (np.abs(angles) <= self.mark_half_angle_rad)
        lx, ly, yaw = _lidar_pose(pose, self.lidar_forward_m)
        points = np.stack([lx + ranges[near] * np.cos(yaw + angles[near]),
                           ly + ranges[near] * np.sin(yaw + angles[near])], axis=1)
        return int(planner.mark_obstacles(points))
