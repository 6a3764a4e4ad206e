"""The search (Algorithm 2): turns in place at a queue of places, scoring every frame.

RotateScan asks for a frame every few ticks while it turns at a set rate and scores each
frame against the imagined object (proposals, colour filter, deep similarity: Algorithms 3
and 4). By default it turns the whole way round, then back to face the turn's best box and
takes it from a fresh frame there: with two fruits of one kind in a room, the first to pass
the threshold is the one that comes into view first, not the one most like what was
imagined (``whole_turn=False`` stops at the first, the paper's Algorithm 2). Boxes the laser
places outside the commanded room (a fruit seen through a doorway) are not matched. A turn
whose best box was not seen again leaves the box's place as a sighting.

PlanSearch fills the queue of places (navigation.search_places: where the robot stands, then
the room's corners in tour order); NextPlace takes the next, a sighting first, and the tree's
one GoTo-then-turn subtree visits it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.motion import turn_rate
from behaviours.sensors import _DrivingBehaviour
from navigation.search_places import PlaceKind, SearchPlace, look_out, near_any, search_places
from perception.geometry import box_bearing, box_position, extents_in
from perception.matcher import Candidate, Match, MatchConfig, best_match, score_frame, threshold_of
from sim_world.house import Box2D, HouseLayout
from sim_world.interface import Frame


def in_room(candidates: list[Candidate], frame: Frame, pose: tuple[float, float, float],
            rejected: list[tuple[float, float]], bounds: Box2D | None, margin_m: float,
            threshold: float) -> tuple[list[Candidate], int]:
    """The candidates not by a rejected place nor placed ``margin_m`` outside ``bounds``.

    Also returns how many over the threshold lay outside. With the pose itself that far
    outside the room (a lost localiser), boxes are not placed against the room.
    """
    if bounds is not None and bounds.distance_m(pose[0], pose[1]) > margin_m:
        bounds = None
    if not rejected and bounds is None:
        return candidates, 0
    kept, elsewhere = [], 0
    for c in candidates:
        point = position_of(c, frame, pose)
        if near_any(point, rejected):
            continue
        if bounds is not None and point is not None and bounds.distance_m(*point) > margin_m:
            elsewhere += c.score >= threshold
            continue
        kept.append(c)
    return kept, elsewhere


def position_of(candidate: Candidate, frame: Frame, pose: tuple[float, float, float]
                ) -> tuple[float, float] | None:
    """Where a candidate of this frame is in the map (None without a laser range)."""
    if candidate.extent is None:
        return None
    k = frame.intrinsics
    return box_position(candidate.box, k.fx_px, k.cx_px, candidate.extent.range_m, pose)


ROOM_MARGIN_M = 0.3
"""A box placed more than this beyond the commanded room's bounds (wall centre lines) is taken
for an object in another room and not matched; it covers the wall's half thickness and the
localisation's error. A pose estimate itself further than this outside the room is a lost
localiser, and boxes are then not placed against the room at all."""


def room_bounds(rooms: Mapping[str, Box2D], room: str) -> Box2D:
    """The commanded room's bounds."""
    if room not in rooms:
        raise KeyError(f"RotateScan: the commanded room {room!r} is not one of "
                       f"{', '.join(sorted(rooms))}")
    return rooms[room]


class RotateScan(_DrivingBehaviour):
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
            again (a FAILURE). A box is taken there only at the full threshold: taken at a
            share of it, near misses of another fruit were (docs/experiment-log.md).
        rooms: Each room's bounds by its canonical name (the map's room dictionary). When
            given, boxes placed over ``room_margin_m`` outside the commanded room are not
            matched, unless the pose estimate is itself outside it: the command asks for
            the object in that room.
        room_margin_m: See :data:`ROOM_MARGIN_M`.
        edge_margin_px: A box within this of the frame's border is not matched: cut, it shows
            part of something, which a turn or another place shows whole.

    Blackboard variables:
        /sensors/camera [r], /sensors/scan [r], /localisation/pose [r]: the pose places
            matches in the map.
        /sensors/odometry [r]: the turn's angle and the best match's heading (smooth,
            where the localiser's heading can jump while turning in place).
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
                 confirm_frames: int = 3, rooms: Mapping[str, Box2D] | None = None,
                 room_margin_m: float = ROOM_MARGIN_M, edge_margin_px: int = 1,
                 name: str = "RotateScan") -> None:
        super().__init__(name)
        self.zoom, self.edge_margin_px = zoom, edge_margin_px
        self.rooms = dict(rooms) if rooms is not None else None
        self.room_margin_m = room_margin_m
        self.elsewhere = 0  # boxes over the threshold placed outside the room, this turn
        self.whole_turn = whole_turn
        self.heading_tolerance_rad = heading_tolerance_rad
        self.confirm_frames = confirm_frames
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
        self.waiting = False  # a frame was asked for on the last tick
        self.lost_frames = 0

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
        self.waiting = False
        self.lost_frames = 0
        self.elsewhere = 0
        self.bb.set(keys.MATCH, None)

    def _accept(self, match: Candidate, frame: Frame) -> Status:
        self._drive(0.0, 0.0)
        self.bb.set(keys.MATCH, Match(match, self.zoom, frame.stamp_s,
                                      frame.intrinsics.width_px, frame.intrinsics.height_px,
                                      position_of(match, frame, self._pose())))
        self.feedback_message = (f"match {match.describe()} after "
                                 f"{math.degrees(self.turned_rad):.0f} deg")
        return Status.SUCCESS

    def _pose(self) -> tuple[float, float, float]:
        x, y, yaw = (float(v) for v in self.bb.get(keys.POSE))
        return x, y, yaw

    def _score(self, frame: Frame) -> Candidate | None:
        """The frame's best box if it reaches the threshold (None if not)."""
        reference = self.bb.get(keys.REFERENCE)
        candidates = score_frame(frame.rgb, reference, self.config,
                                 extents_in(frame.intrinsics, self.bb.get(keys.SCAN)))
        threshold = threshold_of(reference, self.config)
        kept, elsewhere = in_room(candidates, frame, self._pose(), self.bb.get(keys.REJECTED),
                                  None if self.rooms is None
                                  else room_bounds(self.rooms, self.bb.get(keys.ROOM)),
                                  self.room_margin_m, threshold)
        self.elsewhere += elsewhere
        self.bb.set(keys.CANDIDATES, kept)
        k, margin = frame.intrinsics, self.edge_margin_px
        return best_match([c for c in kept if c.box.within(k.width_px, k.height_px, margin)],
                          threshold)

    def _return_to_best(self, yaw: float, best_score: float, heading: float) -> Status:
        """Turn back to the best match's heading, then take it from a fresh frame."""
        error = math.remainder(heading - yaw, math.tau)
        if abs(error) > self.heading_tolerance_rad:
            self.confirming = 0
            w = turn_rate(error, self.angular_radps)
            self._drive(0.0, w)
            self.feedback_message = (f"back to the best match ({best_score:.2f}), "
                                     f"{math.degrees(error):+.0f} deg to go")
            return Status.RUNNING
        self._drive(0.0, 0.0)
        frame = self.bb.get(keys.CAMERA) if self.confirming else None
        if frame is not None:
            match = self._score(frame)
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
        if frame is None and self.waiting:
            # The frame asked for was lost (Camera2BB keeps the request for the next tick):
            # hold the turn until it comes, so that no stretch of the turn goes unseen (a
            # camera that stays dark is the sensor guard's).
            self.lost_frames += 1
            self._drive(0.0, 0.0)
            self.feedback_message = f"frame lost ({self.lost_frames} so far), waiting for it"
            return Status.RUNNING
        self.waiting = False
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
            self._drive(0.0, 0.0)
            self.bb.set(keys.ROTATIONS, int(self.bb.get(keys.ROTATIONS)) + 1)
            if self.best is not None:
                return self._return_to_best(yaw, *self.best)
            elsewhere = (f" ({self.elsewhere} boxes over the threshold lay outside the "
                         "room)" if self.elsewhere else "")
            self.feedback_message = f"full turn, {self.frames} frames, no match{elsewhere}"
            return Status.FAILURE
        if self.ticks % self.frame_every == 0:
            self.bb.set(keys.CAMERA_REQUEST, self.zoom)
            self.asked = self.waiting = True
        self.ticks += 1
        self._drive(0.0, self.angular_radps)
        best = self.bb.get(keys.CANDIDATES)
        top = f", best {best[0].score:.2f}" if best else ""
        self.feedback_message = f"turned {math.degrees(self.turned_rad):.0f} deg{top}"
        return Status.RUNNING





class PlanSearch(py_trees.behaviour.Behaviour):
    """Fill the search's queue: a lead, where the robot stands, the room's corners in tour order.

    Args:
        layout: The house (the commanded room's corners and stored goal).

    Blackboard variables:
        /mission/room [r]
        /search/places [w]: the queue (navigation.search_places.search_places).
        /search/lead [r, w]: an object seen beyond an obstacle, queued first; cleared.
        /search/match [w], /search/sighting [w], /search/place [w]: cleared.
    """

    def __init__(self, layout: HouseLayout, name: str = "PlanSearch") -> None:
        super().__init__(name)
        self.layout = layout
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.ROOM, access=Access.READ)
        for key in (keys.PLACES, keys.MATCH, keys.SIGHTING, keys.PLACE, keys.LEAD):
            self.bb.register_key(key, access=Access.WRITE)
            self.bb.set(key, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with the queue written; FAILURE for a room the house lacks."""
        room = self.layout.resolve_room(self.bb.get(keys.ROOM))
        if room is None:
            self.feedback_message = f"unknown room {self.bb.get(keys.ROOM)!r}"
            return Status.FAILURE
        places = search_places(room.corners_xy_m, room.goal_xy_m, self.bb.get(keys.LEAD))
        self.bb.set(keys.PLACES, places)
        for key in (keys.MATCH, keys.SIGHTING, keys.PLACE, keys.LEAD):
            self.bb.set(key, None)
        self.feedback_message = f"{len(places)} places in {room.name}"
        return Status.SUCCESS


class NextPlace(py_trees.behaviour.Behaviour):
    """Take the search's next place: a sighting the last place's turns left, else the queue's.

    A sighting is looked at once, from :func:`navigation.search_places.look_out`, unless it
    lies by a rejected place or was left by a sighting's own turns. FAILURE ends the tour:
    a match is in hand, or no place is left.

    Blackboard variables:
        /search/places [r, w]: the queue, its first place taken off.
        /search/sighting [r, w]: taken and cleared.
        /search/place [r, w]: the place to go to now.
        /search/match [r], /search/rejected [r], /localisation/pose [r]
    """

    def __init__(self, name: str = "NextPlace") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.PLACES, keys.SIGHTING, keys.PLACE):
            self.bb.register_key(key, access=Access.WRITE)
        for key in (keys.MATCH, keys.REJECTED, keys.POSE):
            self.bb.register_key(key, access=Access.READ)

    def update(self) -> Status:
        """SUCCESS with /search/place set; FAILURE with a match or an empty queue."""
        if self.bb.get(keys.MATCH) is not None:
            self.feedback_message = "a match is in hand: the tour ends"
            return Status.FAILURE
        sighting = self.bb.get(keys.SIGHTING)
        self.bb.set(keys.SIGHTING, None)
        last: SearchPlace | None = self.bb.get(keys.PLACE)
        rejected = self.bb.get(keys.REJECTED) if self.bb.exists(keys.REJECTED) else []
        places: list[SearchPlace] = list(self.bb.get(keys.PLACES) or [])
        if (sighting is not None and (last is None or last.kind is not PlaceKind.SIGHTING)
                and not near_any(sighting, rejected)):
            pose = self.bb.get(keys.POSE)
            place = look_out((float(pose[0]), float(pose[1])), sighting)
        elif places:
            place = places.pop(0)
        else:
            self.feedback_message = "no place left: the tour ends"
            return Status.FAILURE
        self.bb.set(keys.PLACES, places)
        self.bb.set(keys.PLACE, place)
        self.feedback_message = f"{place.label}, {len(places)} left"
        return Status.SUCCESS


class StayHere(py_trees.behaviour.Behaviour):
    """SUCCESS when the search's place is where the robot stands (no drive), else FAILURE.

    Blackboard variables:
        /search/place [r]
    """

    def __init__(self, name: str = "StayHere") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.PLACE, access=Access.READ)

    def update(self) -> Status:
        """See the class docstring."""
        place: SearchPlace | None = self.bb.get(keys.PLACE)
        return Status.SUCCESS if place is not None and place.xy_m is None else Status.FAILURE
