"""The search (Algorithm 2): turn once in place, scoring every frame (Algorithms 3 and 4).

RotateScan asks for a frame every few ticks while it turns at a set rate and scores each
frame against the imagined object (proposals, colour filter, deep similarity). By default it
turns the whole way round, remembers the bearing of the best box that reached the threshold,
turns back to face it and accepts the best box of a fresh frame there: with two fruits of one kind
in a room (the disambiguation suite), the first to pass the threshold is the one that happens
to come into view first, not the one that looks most like what was imagined. With
``whole_turn=False`` it stops on the first frame whose best box passes (the paper's Algorithm
2, a shorter search). The magnified variant renders through the camera's optical zoom (see
perception.magnify). A full turn without a match is a FAILURE, so a selector can move on to
the magnified turn and then to the corner tour. Boxes the laser places outside the commanded
room (a fruit seen through a doorway) are not matched: the command asks for that room's.
A turn whose best box was not seen again from its heading leaves the box's place in the map
as a sighting, which LookCloser (the tree's next branch) drives nearer and looks at again.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.sensors import _RobotBehaviour
from perception.geometry import Extent, box_bearing, box_extent, box_position
from perception.matcher import Candidate, MatchConfig, best_match, score_frame, threshold_of
from perception.proposals import Box
from sim_world.house import Box2D
from sim_world.interface import Frame, LaserScan


@dataclass(frozen=True)
class Match:
    """A box accepted as the object, with where it was seen.

    Attributes:
        candidate: The box and its scores.
        zoom: The zoom of the frame it was found in.
        stamp_s: Simulated time of that frame.
        width_px: Width of that frame.
        height_px: Height of that frame.
        position_xy: Map-frame point of the object (the robot's pose, the box's bearing,
            the laser's range), or None without a laser range.
    """

    candidate: Candidate
    zoom: float
    stamp_s: float
    width_px: int
    height_px: int
    position_xy: tuple[float, float] | None = None


REJECT_RADIUS_M = 0.4
"""A box within this distance of a place the approach lost its match is not matched again (the
localisation's and the laser's errors together stay well under it; two fruits on one table
top are closer, and the second is then found from another side or not at all)."""


def position_of(candidate: Candidate, frame: Frame, pose: tuple[float, float, float]
                ) -> tuple[float, float] | None:
    """Where a candidate of this frame is in the map (None without a laser range)."""
    if candidate.extent is None:
        return None
    k = frame.intrinsics
    return box_position(candidate.box, k.fx_px, k.cx_px, candidate.extent.range_m, pose)


def extents_in(frame: Frame, scan: LaserScan | None) -> Callable[[Box], Extent | None] | None:
    """A box's size in the world for boxes of this frame, from the scan of the same tick.

    The lidar and the camera look the same way from the robot's centre line, so a beam's
    angle is a bearing in the camera's view; the frame's own intrinsics carry its zoom.
    """
    if scan is None:
        return None
    k = frame.intrinsics
    angles, ranges = scan.angles_rad, scan.ranges_m

    def extent(box: Box) -> Extent | None:
        return box_extent(box, k.fx_px, k.fy_px, k.cx_px, angles, ranges)

    return extent


ROOM_MARGIN_M = 0.3
"""A box placed more than this beyond the commanded room's bounds (wall centre lines) is taken
for an object in another room, seen through a doorway, and not matched. The range that places
a box is the laser's through it, in the lidar's plane: for a fruit on a table top it is
whatever stands below or behind the fruit, at most the room's wall; the margin covers the
wall's half thickness and the localisation's error. The robot scans from points inside the
room, so a pose estimate that is itself further than this outside it is a localiser that has
lost the robot (green apple seed 325 jumped 1.3 m into the next room mid-turn): boxes are
then not placed against the room at all."""


def _near(point: tuple[float, float] | None, places: list[tuple[float, float]]) -> bool:
    return point is not None and any(math.dist(point, p) < REJECT_RADIUS_M for p in places)


class RotateScan(_RobotBehaviour):
    """One full turn in place, matching every frame; then back to the best match.

    Args:
        zoom: Camera zoom of the frames (1: plain turn, 2: the magnified turn).
        angular_radps: Turn rate.
        config: Match settings (proposal, colour and size settings; a threshold overriding
            the reference's).
        frame_every: Ask for a frame every this many ticks (at 0.5 rad/s and 10 Hz, every
            third frame still sees an object in the 80 degree view about nine times).
        whole_turn: Turn the whole way and go back to the best match (True), or stop at
            the first (False).
        heading_tolerance_rad: How close to the best match's heading the return must come.
        confirm_frames: Frames scored at that heading before giving up on seeing the match
            again (a FAILURE).
        confirm_ratio: At that heading a box is taken at this share of the threshold: it
            passed the threshold from within a few degrees of there moments before, and a
            score just over the threshold can fall just under it from a slightly different
            view (the proposals' edges move with every pixel).
        rooms: Each room's bounds by its canonical name (the map's room dictionary). When
            given, boxes placed over ``room_margin_m`` outside the commanded room are not
            matched, unless the pose estimate is itself outside it: the command asks for
            the object in that room.
        room_margin_m: See :data:`ROOM_MARGIN_M`.

    Blackboard variables:
        /sensors/camera [r], /sensors/scan [r], /localisation/pose [r]: the pose places
            matches in the map.
        /sensors/odometry [r]: the turn's angle and the best match's heading (the
            localiser's heading can jump while turning in place, which counted as turning:
            turns ended after a few frames).
        /imagination/reference [r]: what boxes are scored against.
        /sensors/camera_request [w]: a frame at this zoom, every tick.
        /search/candidates [w]: the last frame's scored boxes.
        /search/rejected [r]: places of lost matches; boxes there are not matched.
        /mission/room [r]: the commanded room, whose bounds (``rooms``) a match lies in.
        /search/match [w]: the accepted match.
        /search/rotations [w]: turns completed.
        /search/sighting [w]: where the best box lay, when it was not seen again.
    """

    def __init__(self, zoom: float = 1.0, angular_radps: float = 0.5,
                 config: MatchConfig | None = None, frame_every: int = 3,
                 whole_turn: bool = True, heading_tolerance_rad: float = 0.03,
                 confirm_frames: int = 3, confirm_ratio: float = 0.9,
                 rooms: Mapping[str, Box2D] | None = None,
                 room_margin_m: float = ROOM_MARGIN_M, name: str = "RotateScan") -> None:
        super().__init__(name)
        self.zoom = zoom
        self.rooms = dict(rooms) if rooms is not None else None
        self.room_margin_m = room_margin_m
        self.elsewhere = 0  # boxes over the threshold placed outside the room, this turn
        self.whole_turn = whole_turn
        self.heading_tolerance_rad = heading_tolerance_rad
        self.confirm_frames = confirm_frames
        self.confirm_ratio = confirm_ratio
        self.best: tuple[float, float] | None = None  # (score, heading) of the best match
        self.best_place: tuple[float, float] | None = None  # where the best match lay
        self.confirming = 0
        self.frame_every = max(1, frame_every)
        self.ticks = 0
        self.angular_radps = angular_radps
        self.config = config or MatchConfig()
        for key in (keys.CAMERA, keys.SCAN, keys.POSE, keys.ODOMETRY, keys.REFERENCE,
                    keys.ROOM):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.CAMERA_REQUEST, keys.CANDIDATES, keys.MATCH, keys.ROTATIONS,
                    keys.REJECTED, keys.SIGHTING):
            self.bb.register_key(key, access=Access.WRITE)
        self.bb.set(keys.SIGHTING, None, overwrite=False)
        self.bb.set(keys.REJECTED, [], overwrite=False)
        self.bb.set(keys.CANDIDATES, [], overwrite=False)
        self.bb.set(keys.MATCH, None, overwrite=False)
        self.bb.set(keys.ROTATIONS, 0, overwrite=False)
        self.turned_rad = 0.0
        self.last_yaw: float | None = None
        self.frames = 0
        # Frames are scored once this behaviour has asked for one: in the tick it starts,
        # the blackboard may still hold the frame another one asked for (the plain turn's,
        # when the magnified turn starts), at another zoom than the match would record.
        self.asked = False

    def initialise(self) -> None:
        """Start a turn from the current heading."""
        self.turned_rad = 0.0
        self.last_yaw = None
        self.frames = 0
        self.ticks = 0
        self.best = None
        self.best_place = None
        self.confirming = 0
        self.asked = False
        self.elsewhere = 0
        self.bb.set(keys.MATCH, None)

    def _accept(self, match: Candidate, frame: Frame) -> Status:
        self._robot.drive(0.0, 0.0)
        self.bb.set(keys.MATCH, Match(match, self.zoom, frame.stamp_s,
                                      frame.intrinsics.width_px, frame.intrinsics.height_px,
                                      position_of(match, frame, self._pose())))
        self.feedback_message = (f"match {match.describe()} after "
                                 f"{math.degrees(self.turned_rad):.0f} deg")
        return Status.SUCCESS

    def _pose(self) -> tuple[float, float, float]:
        x, y, yaw = (float(v) for v in self.bb.get(keys.POSE))
        return x, y, yaw

    def _score(self, frame: Frame, share: float = 1.0) -> Candidate | None:
        """The frame's best box if it reaches ``share`` of the threshold (None if not)."""
        reference = self.bb.get(keys.REFERENCE)
        candidates = score_frame(frame.rgb, reference, self.config,
                                 extents_in(frame, self.bb.get(keys.SCAN)))
        threshold = share * threshold_of(reference, self.config)
        rejected = self.bb.get(keys.REJECTED)
        bounds = self._room_bounds()
        pose = self._pose()
        if bounds is not None and bounds.distance_m(pose[0], pose[1]) > self.room_margin_m:
            bounds = None  # the pose is not where a scan can be: see ROOM_MARGIN_M
        if rejected or bounds is not None:
            kept = []
            for c in candidates:
                point = position_of(c, frame, pose)
                if _near(point, rejected):
                    continue
                if (bounds is not None and point is not None
                        and bounds.distance_m(*point) > self.room_margin_m):
                    self.elsewhere += c.score >= threshold
                    continue
                kept.append(c)
            candidates = kept
        self.bb.set(keys.CANDIDATES, candidates)
        return best_match(candidates, threshold)

    def _room_bounds(self) -> Box2D | None:
        """The commanded room's bounds, if this scan knows the rooms."""
        if self.rooms is None:
            return None
        room = self.bb.get(keys.ROOM)
        if room not in self.rooms:
            raise KeyError(f"RotateScan: the commanded room {room!r} is not one of "
                           f"{', '.join(sorted(self.rooms))}")
        return self.rooms[room]

    def _return_to_best(self, yaw: float, best_score: float, heading: float) -> Status:
        """Turn back to the best match's heading, then take it from a fresh frame."""
        error = math.remainder(heading - yaw, math.tau)
        if abs(error) > self.heading_tolerance_rad:
            self.confirming = 0
            w = max(-self.angular_radps, min(self.angular_radps, 2.0 * error))
            self._robot.drive(0.0, w)
            self.feedback_message = (f"back to the best match ({best_score:.2f}), "
                                     f"{math.degrees(error):+.0f} deg to go")
            return Status.RUNNING
        self._robot.drive(0.0, 0.0)
        frame = self.bb.get(keys.CAMERA) if self.confirming else None
        if frame is not None:
            match = self._score(frame, self.confirm_ratio)
            if match is not None:
                return self._accept(match, frame)
            if self.confirming >= self.confirm_frames:
                self.feedback_message = f"the best match ({best_score:.2f}) was not seen again"
                if self.best_place is not None:
                    self.bb.set(keys.SIGHTING, self.best_place)
                    x, y = self.best_place
                    self.feedback_message += f"; sighted at ({x:.2f}, {y:.2f})"
                return Status.FAILURE
        self.confirming += 1
        self.bb.set(keys.CAMERA_REQUEST, self.zoom)
        self.feedback_message = f"at the best match's heading, looking ({self.confirming})"
        return Status.RUNNING

    def update(self) -> Status:
        """RUNNING while turning; SUCCESS on a match; FAILURE after a full turn without one."""
        yaw = float(self.bb.get(keys.ODOMETRY).yaw_rad)
        if self.best is not None and self.turned_rad >= math.tau:
            return self._return_to_best(yaw, *self.best)
        if self.last_yaw is not None:
            self.turned_rad += abs(math.remainder(yaw - self.last_yaw, math.tau))
        self.last_yaw = yaw
        frame = self.bb.get(keys.CAMERA) if self.asked else None
        if frame is not None:
            self.frames += 1
            match = self._score(frame)
            if match is not None and not self.whole_turn:
                return self._accept(match, frame)
            if match is not None and (self.best is None or match.score > self.best[0]):
                # Return to face it: a box at the frame's edge is cut off and scores
                # otherwise from a degree further on; centred, the whole fruit is in view.
                k = frame.intrinsics
                self.best = (match.score, yaw + box_bearing(match.box, k.fx_px, k.cx_px))
                self.best_place = position_of(match, frame, self._pose())
        if self.turned_rad >= math.tau:
            self._robot.drive(0.0, 0.0)
            self.bb.set(keys.ROTATIONS, int(self.bb.get(keys.ROTATIONS)) + 1)
            if self.best is not None:
                return self._return_to_best(yaw, *self.best)
            elsewhere = (f" ({self.elsewhere} boxes over the threshold lay outside the "
                         "room)" if self.elsewhere else "")
            self.feedback_message = f"full turn, {self.frames} frames, no match{elsewhere}"
            return Status.FAILURE
        if self.ticks % self.frame_every == 0:
            self.bb.set(keys.CAMERA_REQUEST, self.zoom)
            self.asked = True
        self.ticks += 1
        self._robot.drive(0.0, self.angular_radps)
        best = self.bb.get(keys.CANDIDATES)
        top = f", best {best[0].score:.2f}" if best else ""
        self.feedback_message = f"turned {math.degrees(self.turned_rad):.0f} deg{top}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        """Stop the wheels however it ended."""
        if self.robot is not None:
            self.robot.drive(0.0, 0.0)


LOOK_CLOSER_M = 1.0
"""How far short of a sighting LookCloser's goal lies, on the line from the robot to it: near
enough that a fruit too small to be proposed from afar (a 7-pixel apple 4 m off, whose box
passed only at the frame's edge, where the lens stretches it) is a dozen pixels across, far
enough that it is still in view when the robot faces it."""


class TakeSighting(py_trees.behaviour.Behaviour):
    """SUCCESS with a goal near the last sighting, which it takes off the blackboard.

    FAILURE when there is none, or when it lies by a rejected place (the approach lost a
    match there): the tree then moves on, to the corner tour or the next corner.

    Args:
        look_m: See :data:`LOOK_CLOSER_M`.

    Blackboard variables:
        /search/sighting [r, w]: read, then cleared (a sighting is visited once).
        /search/rejected [r]
        /localisation/pose [r]
        /search/look_goal [w]: (x, y), ``look_m`` short of the sighting.
    """

    def __init__(self, look_m: float = LOOK_CLOSER_M, name: str = "TakeSighting") -> None:
        super().__init__(name)
        self.look_m = look_m
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.SIGHTING, access=Access.WRITE)
        self.bb.register_key(keys.LOOK_GOAL, access=Access.WRITE)
        for key in (keys.REJECTED, keys.POSE):
            self.bb.register_key(key, access=Access.READ)
        self.bb.set(keys.SIGHTING, None, overwrite=False)
        self.bb.set(keys.LOOK_GOAL, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with /search/look_goal set; FAILURE with nothing to look at."""
        sighting = self.bb.get(keys.SIGHTING)
        self.bb.set(keys.SIGHTING, None)
        if sighting is None:
            self.feedback_message = "no sighting"
            return Status.FAILURE
        rejected = self.bb.get(keys.REJECTED) if self.bb.exists(keys.REJECTED) else []
        if _near(sighting, rejected):
            self.feedback_message = "the sighting lies by a rejected place"
            return Status.FAILURE
        pose = self.bb.get(keys.POSE)
        x, y = float(pose[0]), float(pose[1])
        sx, sy = sighting
        d = math.hypot(sx - x, sy - y)
        share = max(0.0, d - self.look_m) / d if d > 0 else 0.0
        goal = (x + share * (sx - x), y + share * (sy - y))
        self.bb.set(keys.LOOK_GOAL, goal)
        self.feedback_message = (f"looking closer at ({sx:.2f}, {sy:.2f}) from "
                                 f"({goal[0]:.2f}, {goal[1]:.2f})")
        return Status.SUCCESS
