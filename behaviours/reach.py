"""After the approach's stop: is the object in reach? If it stands on a table, go round to it.

CheckReach judges by the robot's own sensors (perception.support): an object whose box
reaches down to the floor at the laser's return is on the floor, in reach where it lies ahead
and the laser puts it near; one on a table is where the ray through its box meets the top,
in reach only within ``reach_m`` and ahead (navigation.reach.in_reach); one beyond what the
laser stopped at is not in reach, and leaves a lead for the next search. PlanReach picks the
table's side nearest the object that the map leaves free (navigation.reach.reach_poses) or,
with none, ends the mission as ``out_of_reach`` with the distance in the reason. The subtree
(``executive.tree.reach_it``) then drives there, in, faces the object and checks again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import py_trees
from numpy.typing import NDArray
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.approach import ApproachConfig, Stop, _Approaching
from behaviours.outcome import Outcome, record
from behaviours.track import Sighting
from navigation.costmap import LETHAL, CostMap
from navigation.reach import Occupied, ReachConfig, in_reach, nearest_side_m, reach_poses
from perception.support import OnSupport, Place, Placement, Support, lidar_xy, place_object


def _pose(bb: py_trees.blackboard.Client) -> tuple[float, float, float]:
    x, y, yaw = (float(v) for v in bb.get(keys.POSE))
    return x, y, yaw


class CheckReach(_Approaching):
    """SUCCESS where the object is in reach by the robot's own estimate, else FAILURE.

    Placed by :func:`perception.support.place_object` on this frame's box: on the floor or on
    a table, the object's point (by the laser, or where the ray meets the top) must be in
    reach; beyond what the laser stopped at (on the floor behind a table), it is not. Where
    the box is not in this frame (lost close up), the place found before
    (``/approach/support``) decides, or, with none, the frame the approach last followed it
    in (``FollowedObject.sighting``), or, with none, the laser's stop.

    A place found again that lies further than ``moved_m`` from the one found before is of
    another fruit on the same table: the place found before stands.

    Args:
        supports: The map's tables.
        config: The approach's settings (its ``reach`` and ``mount``).
        declare: A FAILURE records ``out_of_reach`` (the last check, after going round).

    Blackboard variables:
        /localisation/pose [r], /approach/stop [r]; /approach/support [w]: the table and the
        object's place on it, or None on the floor; /outcome [w] (``declare``); /search/lead
        [w]: where an object beyond what the laser stopped at meets the floor, for the next
        search to go round to; the rest as _Approaching.
    """

    moved_m = 0.25

    def __init__(self, supports: Sequence[Support], config: ApproachConfig | None = None,
                 declare: bool = False, name: str = "InReach") -> None:
        super().__init__(config, name)
        self.supports, self.declare = tuple(supports), declare
        self.reach, self.mount = self.config.reach, self.config.mount
        self.size = self.config.match.size
        for key in (keys.POSE, keys.STOP):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.SUPPORT, keys.OUTCOME, keys.LEAD):
            self.bb.register_key(key, access=Access.WRITE)
            self.bb.set(key, None, overwrite=False)

    def update(self) -> Status:
        """See the class docstring."""
        frame = self._frame()
        if frame is None:
            return Status.RUNNING
        self._drive(0.0, 0.0)
        scan, pose = self.bb.get(keys.SCAN), _pose(self.bb)
        box = self.track.follow(frame, scan) or self.track.refind(frame, scan)
        before: OnSupport | None = self.bb.get(keys.SUPPORT)
        last = self.track.sighting
        sight = (self._sighting(frame, box) if box is not None
                 else last if before is None else None)
        if sight is not None:
            seen = self._placed(sight)
            if seen.place is Place.BEYOND:
                self.bb.set(keys.LEAD, seen.floor_xy)
                self.feedback_message = "beyond what the laser stopped at: not in reach"
                return Status.FAILURE
            if seen.place is Place.FLOOR and before is None:
                return self._on_floor(pose, sight, seen)
            where = seen.on
            if before is not None and (where is None or math.dist(where.xy, before.xy)
                                       > self.moved_m):
                where = before
        else:
            where = before  # not in view: where it was placed before
        self.bb.set(keys.SUPPORT, where)
        if where is None:
            self.feedback_message = "on the floor, at the laser's stop: in reach"
            return Status.SUCCESS
        return self._judge(pose, where.xy, f"on the {where.support.name}")

    def _judge(self, pose: tuple[float, float, float], xy: tuple[float, float], on: str
               ) -> Status:
        """SUCCESS where the object at ``xy`` is in reach; else FAILURE (declared, if so)."""
        d = math.dist(pose[:2], xy)
        if in_reach(pose, xy, self.reach):
            self.feedback_message = f"{on}, {d:.2f} m away: in reach"
            return Status.SUCCESS
        self.feedback_message = f"{on}, {d:.2f} m away: not in reach"
        if self.declare:
            record(self.bb, Outcome("out_of_reach", f"out of reach: {on}, {d:.2f} m from the "
                                    f"robot (reach {self.reach.reach_m} m)"))
        return Status.FAILURE

    def _on_floor(self, pose: tuple[float, float, float], sight: Sighting, seen: Placement
                  ) -> Status:
        """A fruit on the floor: in reach where it lies ahead and near.

        Near: within ``floor_reach_m`` by the laser, and not ``beyond_stop_m`` beyond what the
        approach stopped at (another fruit in front of it); or, where the laser's range in its
        box makes the box no fruit's size (a tracker's box that slid), at the approach's stop.
        """
        k, box = sight.intrinsics, sight.box
        off = math.remainder(sight.pose[2] + math.atan2(k.cx_px - box.centre[0], k.fx_px)
                             - pose[2], math.tau)
        if abs(off) > math.radians(self.reach.facing_deg):
            self.feedback_message = (f"on the floor, {math.degrees(off):+.0f} deg off ahead: "
                                     "not in reach")
            return Status.FAILURE
        size_m = (None if sight.laser_range_m is None
                  else max(box.w, box.h) * sight.laser_range_m / k.fx_px)
        if seen.floor_xy is None or size_m is None or not (self.size.min_m <= size_m
                                                           <= self.size.max_m):
            self.feedback_message = "on the floor, ahead at the laser's stop: in reach"
            return Status.SUCCESS
        d = math.dist(pose[:2], seen.floor_xy)
        stop: Stop | None = self.bb.get(keys.STOP)
        if stop is not None and (math.dist(lidar_xy(pose, self.mount), seen.floor_xy)
                                 - stop.range_m > self.reach.beyond_stop_m):
            self.feedback_message = (f"on the floor, {d:.2f} m ahead, beyond what stopped the "
                                     f"approach {stop.range_m:.2f} m ahead: not in reach")
            return Status.FAILURE
        if d <= self.reach.floor_reach_m:
            self.feedback_message = f"on the floor, {d:.2f} m ahead: in reach"
            return Status.SUCCESS
        self.feedback_message = f"on the floor, {d:.2f} m ahead: not in reach"
        return Status.FAILURE

    def _placed(self, seen: Sighting) -> Placement:
        return place_object(seen.box, seen.intrinsics, self.mount, seen.pose,
                            seen.laser_range_m, self.supports, seen.intrinsics.height_px)


def occupied_in(costmap: CostMap) -> Occupied:
    """The cost map's test of points: its obstacles (the map's and the laser's).

    Not its inflation; outside the grid counts as occupied.
    """
    lethal = costmap.costs >= LETHAL
    rows, cols = lethal.shape
    ox, oy = costmap.origin_xy_m

    def occupied(xs: NDArray[np.float64], ys: NDArray[np.float64]) -> NDArray[np.bool_]:
        r = np.floor((ys - oy) / costmap.resolution_m).astype(np.int64)
        c = np.floor((xs - ox) / costmap.resolution_m).astype(np.int64)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        hit = np.ones(r.shape, dtype=bool)
        hit[inside] = lethal[r[inside], c[inside]]
        return hit

    return occupied


class PlanReach(py_trees.behaviour.Behaviour):
    """The side of the table to reach the object from; else the mission ends ``out_of_reach``.

    Where the robot already stands out from the chosen side, facing it, the drive in starts
    from where it is.

    Blackboard variables:
        /approach/support [r], /localisation/pose [r], /services/planner [r]
        /approach/reach [w]: the chosen side (navigation.reach.ReachPose).
        /outcome [w]: ``out_of_reach`` when no side will do.
    """

    def __init__(self, reach: ReachConfig | None = None, name: str = "PlanReach") -> None:
        super().__init__(name)
        self.reach = reach or ReachConfig()
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.SUPPORT, keys.POSE, keys.PLANNER):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.REACH, keys.OUTCOME):
            self.bb.register_key(key, access=Access.WRITE)
        self.bb.set(keys.REACH, None, overwrite=False)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with a side; FAILURE on the floor, or out of reach (recorded)."""
        where: OnSupport | None = self.bb.get(keys.SUPPORT)
        if where is None:
            self.feedback_message = "not on a table"
            return Status.FAILURE
        bounds = where.support.bounds
        poses = reach_poses(where.xy, bounds, occupied_in(self.bb.get(keys.PLANNER).costmap),
                            self.reach)
        if not poses:
            d = nearest_side_m(where.xy, bounds, self.reach)
            why = (f"{d:.2f} m from the nearest stop beside it"
                   if d > self.reach.reach_m + self.reach.plan_slack_m
                   else "the map leaves no way to the sides near enough to it")
            record(self.bb, Outcome("out_of_reach", f"out of reach: on the {where.support.name}"
                                    f", {why} (reach {self.reach.reach_m} m)"))
            self.feedback_message = f"no side of the {where.support.name} reaches it"
            return Status.FAILURE
        best = poses[0]
        self.bb.set(keys.REACH, best.from_here(_pose(self.bb)[:2]))
        self.feedback_message = f"from the {best.side} side, {best.distance_m:.2f} m"
        return Status.SUCCESS


class AtApproach(py_trees.behaviour.Behaviour):
    """SUCCESS when the robot is within ``radius_m`` of the chosen side's approach pose.

    Blackboard variables:
        /approach/reach [r], /localisation/pose [r]
    """

    def __init__(self, radius_m: float = 0.15, name: str = "AtApproach") -> None:
        super().__init__(name)
        self.radius_m = radius_m
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.REACH, keys.POSE):
            self.bb.register_key(key, access=Access.READ)

    def update(self) -> Status:
        """See the class docstring."""
        d = math.dist(_pose(self.bb)[:2], self.bb.get(keys.REACH).approach_xy)
        self.feedback_message = f"{d:.2f} m from the approach pose"
        return Status.SUCCESS if d <= self.radius_m else Status.FAILURE
