"""The search (Algorithm 2): turn once in place, scoring every frame (Algorithms 3 and 4).

RotateScan asks for a frame on every tick while it turns at a set rate, scores each frame
against the imagined object (proposals, colour filter, deep similarity) and stops the robot
on the first tick whose best box reaches the threshold. The magnified variant renders through
the camera's optical zoom (see perception.magnify). A full turn without a match is a FAILURE,
so a selector can move on to the magnified turn and then to the corner tour.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from py_trees.common import Access, Status

from behaviours import keys
from behaviours.sensors import _RobotBehaviour
from perception.geometry import Extent, box_extent
from perception.matcher import Candidate, MatchConfig, best_match, score_frame, threshold_of
from perception.proposals import Box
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
    """

    candidate: Candidate
    zoom: float
    stamp_s: float
    width_px: int
    height_px: int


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


class RotateScan(_RobotBehaviour):
    """One full turn in place, matching every frame; stops at the first match.

    Args:
        zoom: Camera zoom of the frames (1: plain turn, 2: the magnified turn).
        angular_radps: Turn rate.
        config: Match settings (proposal, colour and size settings; a threshold overriding
            the reference's).
        frame_every: Ask for a frame every this many ticks (at 0.5 rad/s and 10 Hz, every
            third frame still sees an object in the 80 degree view about nine times).

    Blackboard variables:
        /sensors/camera [r], /sensors/scan [r], /localisation/pose [r]
        /imagination/reference [r]: what boxes are scored against.
        /sensors/camera_request [w]: a frame at this zoom, every tick.
        /search/candidates [w]: the last frame's scored boxes.
        /search/match [w]: the accepted match.
        /search/rotations [w]: turns completed.
    """

    def __init__(self, zoom: float = 1.0, angular_radps: float = 0.5,
                 config: MatchConfig | None = None, frame_every: int = 3,
                 name: str = "RotateScan") -> None:
        super().__init__(name)
        self.zoom = zoom
        self.frame_every = max(1, frame_every)
        self.ticks = 0
        self.angular_radps = angular_radps
        self.config = config or MatchConfig()
        for key in (keys.CAMERA, keys.SCAN, keys.POSE, keys.REFERENCE):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.CAMERA_REQUEST, keys.CANDIDATES, keys.MATCH, keys.ROTATIONS):
            self.bb.register_key(key, access=Access.WRITE)
        self.bb.set(keys.CANDIDATES, [], overwrite=False)
        self.bb.set(keys.MATCH, None, overwrite=False)
        self.bb.set(keys.ROTATIONS, 0, overwrite=False)
        self.turned_rad = 0.0
        self.last_yaw: float | None = None
        self.frames = 0

    def initialise(self) -> None:
        """Start a turn from the current heading."""
        self.turned_rad = 0.0
        self.last_yaw = None
        self.frames = 0
        self.ticks = 0
        self.bb.set(keys.MATCH, None)

    def update(self) -> Status:
        """RUNNING while turning; SUCCESS on a match; FAILURE after a full turn."""
        yaw = float(self.bb.get(keys.POSE)[2])
        if self.last_yaw is not None:
            self.turned_rad += abs(math.remainder(yaw - self.last_yaw, math.tau))
        self.last_yaw = yaw
        frame = self.bb.get(keys.CAMERA)
        if frame is not None:
            self.frames += 1
            reference = self.bb.get(keys.REFERENCE)
            candidates = score_frame(frame.rgb, reference, self.config,
                                     extents_in(frame, self.bb.get(keys.SCAN)))
            self.bb.set(keys.CANDIDATES, candidates)
            match = best_match(candidates, threshold_of(reference, self.config))
            if match is not None:
                self._robot.drive(0.0, 0.0)
                self.bb.set(keys.MATCH, Match(match, self.zoom, frame.stamp_s,
                                              frame.intrinsics.width_px,
                                              frame.intrinsics.height_px))
                self.feedback_message = (f"match {match.describe()} after "
                                         f"{math.degrees(self.turned_rad):.0f} deg")
                return Status.SUCCESS
        if self.turned_rad >= math.tau:
            self._robot.drive(0.0, 0.0)
            self.bb.set(keys.ROTATIONS, int(self.bb.get(keys.ROTATIONS)) + 1)
            self.feedback_message = f"full turn, {self.frames} frames, no match"
            return Status.FAILURE
        if self.ticks % self.frame_every == 0:
            self.bb.set(keys.CAMERA_REQUEST, self.zoom)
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
