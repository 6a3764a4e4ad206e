"""Algorithm 5 as small behaviours: track the matched box, align on it, drive up to it.

The approach subtree (``executive.tree.align_and_approach``) sequences them: StartTrack
carries the match's box into a plain frame and starts the tracker (``/approach/track``);
AlignOnBox turns until the box is centred; DriveToBox drives, steering on the box, until the
laser ahead reads the safe distance; close up, where the fruit drops out of the camera's view,
LastStretch goes on by the laser alone. Where what the laser stopped at cannot be the object
(:func:`perception.geometry.object_beyond_stop`), or the robot is stalled
(:class:`navigation.stall.StallMonitor`), DriveToBox writes a detour
(:func:`navigation.detour.plan_detour`) and fails; the subtree then drives round on the
motion primitives (behaviours.motion), LookForObject finds the object again, and the
approach runs once more with no detour left. An object lost for good is rejected: its place
goes to ``/search/rejected`` so that the next search does not take the same box again.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.motion import TURN_TOLERANCE_RAD, turn_rate
from behaviours.sensors import _DrivingBehaviour
from behaviours.track import FollowedObject, Sighting, TrackConfig
from navigation.detour import DetourConfig, clearer_side, plan_detour
from navigation.reach import ReachConfig
from navigation.stall import StallConfig, StallMonitor
from perception.geometry import BlockedTest, box_extent, object_beyond_stop
from perception.matcher import Match, MatchConfig
from perception.proposals import Box
from perception.support import CameraMount
from sim_world.interface import Frame


@dataclass(frozen=True)
class ApproachConfig:
    """Settings of Algorithm 5 (measurements behind them: docs/experiment-log.md).

    Attributes:
        align_px: Centre-column tolerance for the alignment.
        turn_radps: Largest turn rate while aligning.
        turn_gain: Turn rate per pixel of offset (rad/s per px), capped by ``turn_radps``.
        speed_mps: Forward speed of the approach.
        steer_gain: Turn rate per pixel of offset while driving.
        safe_distance_m: Stop when the laser ahead reads this (the lidar sits 1 cm behind
            the base's front; at 0.2 m a banana lying end on has its centre within reach).
        blind_cone_deg: The last stretch, and its stop, go by the nearest return within
            this of straight ahead.
        reacquire_frames: Frames to look for a lost object before failing.
        sweep_deg: After a detour, an object not in view is looked for this far to either
            side of the heading the detour ended on.
        back_m: How far a stalled robot backs off before its detour.
        track: The tracker's settings (the last stretch starts within its ``blind_m``).
        blocked: When a stop is at an obstacle, not the object.
        detour: The way round.
        stall: When the robot is stalled.
        reach: When the object is in reach, and from where on a table (behaviours.reach).
        mount: The camera's and the lidar's mounting (the robot's calibration).
    """

    align_px: float = 8.0
    turn_radps: float = 0.4
    turn_gain: float = 0.006
    speed_mps: float = 0.2
    steer_gain: float = 0.003
    safe_distance_m: float = 0.2
    blind_cone_deg: float = 20.0
    reacquire_frames: int = 10
    sweep_deg: float = 60.0
    back_m: float = 0.2
    track: TrackConfig = field(default_factory=TrackConfig)
    blocked: BlockedTest = field(default_factory=BlockedTest)
    detour: DetourConfig = field(default_factory=DetourConfig)
    stall: StallConfig = field(default_factory=StallConfig)
    reach: ReachConfig = field(default_factory=ReachConfig)
    mount: CameraMount = field(default_factory=CameraMount)

    @property
    def match(self) -> MatchConfig:
        """The refinding match's settings."""
        return self.track.match


class StopReason(enum.Enum):
    """Why an approach stopped where it did (``/approach/stop``)."""

    AT_OBJECT = "at the object, by laser and camera"
    BY_LASER = "close up, by the laser alone"
    STALLED = "held on the last stretch, the object this near ahead"


@dataclass(frozen=True)
class Stop:
    """Where an approach ended: why, and the laser's range to what is ahead."""

    reason: StopReason
    range_m: float


def unzoom(box: Box, zoom: float, width_px: int, height_px: int) -> Box:
    """A box from a frame rendered at ``zoom`` in the coordinates of a zoom-1 frame."""
    cx, cy = width_px / 2.0, height_px / 2.0
    x0 = cx + (box.x - cx) / zoom
    y0 = cy + (box.y - cy) / zoom
    return Box(round(x0), round(y0), max(2, round(box.w / zoom)), max(2, round(box.h / zoom)))


class _Approaching(_DrivingBehaviour):
    """Shared by the approach's behaviours: the track, a plain frame a tick, rejection.

    Blackboard variables:
        /approach/track [r], /search/match [r], /sensors/camera [r], /sensors/scan [r],
        /sensors/odometry [r], /imagination/reference [r], /localisation/pose [r]
        /sensors/camera_request [w]: a plain frame every tick.
        /search/rejected [w]: the match's place, appended when the object is lost for good.
    """

    def __init__(self, config: ApproachConfig | None, name: str) -> None:
        super().__init__(name)
        self.config = config or ApproachConfig()
        for key in (keys.TRACK, keys.MATCH, keys.CAMERA, keys.SCAN, keys.ODOMETRY,
                    keys.REFERENCE, keys.POSE):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.CAMERA_REQUEST, keys.REJECTED):
            self.bb.register_key(key, access=Access.WRITE)
        self.bb.set(keys.REJECTED, [], overwrite=False)

    @property
    def track(self) -> FollowedObject:
        track: FollowedObject = self.bb.get(keys.TRACK)
        return track

    def _frame(self) -> Frame | None:
        """This tick's frame (None: wheels stopped, wait); asks for the next one."""
        self.bb.set(keys.CAMERA_REQUEST, 1.0)
        frame: Frame | None = self.bb.get(keys.CAMERA)
        if frame is None:
            self._drive(0.0, 0.0)
            self.feedback_message = "waiting for a frame"
        return frame

    def _lost(self, frame: Frame) -> Box | Status:
        """Look for a lost object: its box, RUNNING while looking, FAILURE when given up."""
        self._drive(0.0, 0.0)
        found = self.track.refind_and_start(frame, self.bb.get(keys.SCAN))
        if found is not None:
            return found
        self.feedback_message = f"lost the object ({self.track.missing} frames)"
        if self.track.missing < self.config.reacquire_frames:
            return Status.RUNNING
        self._reject()
        return Status.FAILURE

    def _sighting(self, frame: Frame, box: Box) -> Sighting:
        """The object's box in this frame, with the camera, the pose and the laser in it."""
        k, scan = frame.intrinsics, self.bb.get(keys.SCAN)
        extent = box_extent(box, k.fx_px, k.fy_px, k.cx_px, scan.angles_rad, scan.ranges_m)
        x, y, yaw = (float(v) for v in self.bb.get(keys.POSE))
        return Sighting(box, k, (x, y, yaw), None if extent is None else extent.range_m)

    def _remember(self, frame: Frame, box: Box) -> None:
        """Keep where the object was followed this frame (the reach check's, if it is lost)."""
        self.track.sighting = self._sighting(frame, box)

    def _reject(self) -> None:
        match: Match | None = self.bb.get(keys.MATCH)
        if match is not None and match.position_xy is not None:
            self.bb.set(keys.REJECTED, [*self.bb.get(keys.REJECTED), match.position_xy])



class StartTrack(_Approaching):
    """Start the tracker on the match's box, in the first plain frame rendered after it.

    A magnified match's box is carried into plain-frame coordinates (about the image centre,
    by 1/zoom), and its own frame, still on the blackboard in the tick the search succeeded,
    is not the one to start on.

    Blackboard variables:
        /search/match [r], /sensors/camera [r], /imagination/reference [r]
        /approach/track [w]: a new FollowedObject.
        /approach/detour [w], /approach/stop [w], /approach/support [w], /approach/reach [w]:
        cleared.
    """

    def __init__(self, config: ApproachConfig | None = None, name: str = "StartTrack") -> None:
        super().__init__(config, name)
        for key in (keys.TRACK, keys.DETOUR, keys.STOP, keys.SUPPORT, keys.REACH):
            self.bb.register_key(key, access=Access.WRITE)
            self.bb.set(key, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS once tracking; FAILURE without a match; RUNNING waiting for a frame."""
        match: Match | None = self.bb.get(keys.MATCH)
        if match is None:
            self.feedback_message = "no match to approach"
            return Status.FAILURE
        frame = self._frame()
        if frame is None:
            return Status.RUNNING
        if match.zoom != 1.0 and frame.stamp_s <= match.stamp_s:
            self.feedback_message = "waiting for a plain frame"
            return Status.RUNNING
        box = unzoom(match.candidate.box, match.zoom, match.width_px, match.height_px)
        track = FollowedObject(self.bb.get(keys.REFERENCE), self.config.track)
        track.start(frame, box)
        self.bb.set(keys.TRACK, track)
        for key in (keys.DETOUR, keys.STOP, keys.SUPPORT, keys.REACH):
            self.bb.set(key, None)
        self.feedback_message = f"tracking {box.as_tuple()}"
        return Status.SUCCESS


class AlignOnBox(_Approaching):
    """Turn in place until the tracked box's centre is within ``align_px`` of the frame's.

    Blackboard variables: see :class:`_Approaching`.
    """

    def __init__(self, config: ApproachConfig | None = None, name: str = "AlignOnBox") -> None:
        super().__init__(config, name)

    def update(self) -> Status:
        """RUNNING while turning or looking; SUCCESS centred; FAILURE with the object lost."""
        frame = self._frame()
        if frame is None:
            return Status.RUNNING
        box = self.track.follow(frame, self.bb.get(keys.SCAN)) or self._lost(frame)
        if isinstance(box, Status):
            return box
        c = self.config
        offset_px = box.centre[0] - frame.intrinsics.cx_px  # > 0: right of centre
        if abs(offset_px) <= c.align_px:
            self.feedback_message = "centred"
            return Status.SUCCESS
        self._drive(0.0, -max(-c.turn_radps, min(c.turn_radps, c.turn_gain * offset_px)))
        self.feedback_message = f"aligning, {offset_px:+.0f} px off centre"
        return Status.RUNNING


class DriveToBox(_Approaching):
    """Drive at the tracked box, steering on it, until the laser ahead reads the safe distance.

    SUCCESS at the object (``/approach/stop``), or with the object lost close up (the last
    stretch is the laser's). FAILURE when blocked or stalled, with ``/approach/detour``
    written if ``may_detour``; or with the object lost for good (rejected).

    Args:
        config: Settings.
        may_detour: Whether a block or a stall plans a detour (else: a block is the stop, a
            stall a failure).

    Blackboard variables:
        /approach/detour [w], /approach/stop [w]; the rest as :class:`_Approaching`.
    """

    def __init__(self, config: ApproachConfig | None = None, may_detour: bool = True,
                 name: str = "DriveToBox") -> None:
        super().__init__(config, name)
        self.may_detour = may_detour
        self.stall = StallMonitor(self.config.stall)
        for key in (keys.DETOUR, keys.STOP):
            self.bb.register_key(key, access=Access.WRITE)
            self.bb.set(key, None, overwrite=False)

    def initialise(self) -> None:
        """Judge stalls from here."""
        self.stall.reset()

    def update(self) -> Status:
        """See the class docstring."""
        frame = self._frame()
        if frame is None:
            return Status.RUNNING
        c, scan = self.config, self.bb.get(keys.SCAN)
        ahead = scan.ahead_m()
        tracked = self.track.follow(frame, scan)
        if tracked is None and ahead <= c.track.blind_m:
            self.feedback_message = f"lost close up, {ahead:.2f} m: the laser goes on"
            return Status.SUCCESS
        box = tracked or self._lost(frame)
        if isinstance(box, Status):
            return box
        self._remember(frame, box)
        if ahead <= c.safe_distance_m:
            self._drive(0.0, 0.0)
            beyond = (object_beyond_stop(box, self.track.refind(frame, None),
                                         (frame.intrinsics.width_px, frame.intrinsics.height_px),
                                         frame.intrinsics, scan, ahead, c.blocked)
                      if self.may_detour else None)
            if beyond is not None:
                return self._detour(ahead, beyond, 0.0, f"blocked {ahead:.2f} m ahead, the "
                                    f"object {beyond:.1f} m or more away")
            self.bb.set(keys.STOP, Stop(StopReason.AT_OBJECT, ahead))
            self.feedback_message = f"stopped {ahead:.2f} m from the object"
            return Status.SUCCESS
        x, y, _ = self._odometry()
        if self.stall.update((x, y), ahead, scan.ranges_m):
            self._drive(0.0, 0.0)
            if not self.may_detour:
                self.feedback_message = f"stalled {ahead:.2f} m from the laser's return again"
                return Status.FAILURE
            # What holds it is at its base; the object is no further than the laser's return.
            return self._detour(0.0, ahead, c.back_m, f"stalled, the laser ahead at {ahead:.2f} m")
        offset_px = box.centre[0] - frame.intrinsics.cx_px
        w = -max(-c.turn_radps, min(c.turn_radps, c.steer_gain * offset_px))
        self._drive(c.speed_mps, w)
        self.feedback_message = f"approaching, laser {ahead:.2f} m, {offset_px:+.0f} px"
        return Status.RUNNING

    def _detour(self, ahead_m: float, beyond_m: float, back_m: float, why: str) -> Status:
        scan = self.bb.get(keys.SCAN)
        side = clearer_side(scan.angles_rad, scan.ranges_m, scan.range_max_m,
                            self.config.detour.sector_deg)
        plan = plan_detour(self._odometry(), side, ahead_m, beyond_m, self.config.detour, back_m)
        self.bb.set(keys.DETOUR, plan)
        self.feedback_message = f"{why}: detour to the {side.name.lower()}"
        return Status.FAILURE


class LastStretch(_Approaching):
    """Drive on by the laser alone, at half speed, to the safe distance from its nearest return.

    The nearest return within ``blind_cone_deg`` of ahead: a fruit a few centimetres off the
    line slips out of the narrow beams straight ahead as the robot nears it. Straight on, not
    turning onto that return, which may be another fruit beside the one it aligned on.

    Blackboard variables:
        /approach/stop [w]; /sensors/scan [r], /sensors/odometry [r]; /search/rejected [w].
    """

    def __init__(self, config: ApproachConfig | None = None, name: str = "LastStretch") -> None:
        super().__init__(config, name)
        self.stall = StallMonitor(self.config.stall)
        self.bb.register_key(keys.STOP, access=Access.WRITE)
        self.bb.set(keys.STOP, None, overwrite=False)

    def initialise(self) -> None:
        """Judge stalls on this range from here."""
        self.stall.reset()

    def update(self) -> Status:
        """RUNNING while driving; SUCCESS at the safe distance or held there; FAILURE if gone."""
        c, scan = self.config, self.bb.get(keys.SCAN)
        if self.bb.get(keys.STOP) is not None:
            return Status.SUCCESS  # DriveToBox stopped at the object
        near_m = scan.ahead_m(math.radians(c.blind_cone_deg))
        stop = (StopReason.BY_LASER if near_m <= c.safe_distance_m else StopReason.STALLED
                if self.stall.update(self._odometry()[:2], near_m, scan.ranges_m) else None)
        if stop is not None:
            self._drive(0.0, 0.0)
            self.bb.set(keys.STOP, Stop(stop, near_m))
            self.feedback_message = f"stopped {near_m:.2f} m from the object: {stop.value}"
            return Status.SUCCESS
        if near_m > c.track.blind_m:
            self._drive(0.0, 0.0)
            self._reject()
            self.feedback_message = f"the laser lost the object ({near_m:.2f} m ahead)"
            return Status.FAILURE
        self._drive(c.speed_mps / 2, 0.0)
        self.feedback_message = f"last stretch by laser, {near_m:.2f} m"
        return Status.RUNNING


class LookForObject(_Approaching):
    """After a detour: find the object again by matching, sweeping to either side for it.

    Looks ``sweep_deg`` left, then right, then back along the heading it started on, matching
    every frame; then waits ``reacquire_frames`` frames more before it gives up and rejects
    the place. SUCCESS once the object is tracked again.

    Blackboard variables: see :class:`_Approaching`.
    """

    def __init__(self, config: ApproachConfig | None = None,
                 name: str = "LookForObject") -> None:
        super().__init__(config, name)
        self.headings: list[float] = []

    def initialise(self) -> None:
        """Sweep about the current heading."""
        yaw = self._odometry()[2]
        s = math.radians(self.config.sweep_deg)
        self.headings = [yaw + s, yaw - s, yaw]
        self.track.tracking = False  # the tracker's template is of the old view
        self.track.missing = 0

    def update(self) -> Status:
        """RUNNING while looking; SUCCESS when found; FAILURE when given up."""
        frame = self._frame()
        if frame is None:
            return Status.RUNNING
        self._drive(0.0, 0.0)
        found = self.track.refind(frame, self.bb.get(keys.SCAN))
        if found is not None:
            self.track.start(frame, found)
            self.feedback_message = "found it again"
            return Status.SUCCESS
        yaw = self._odometry()[2]
        while self.headings:
            error = math.remainder(self.headings[0] - yaw, math.tau)
            if abs(error) > TURN_TOLERANCE_RAD:
                c = self.config
                self._drive(0.0, turn_rate(error, c.turn_radps))
                self.feedback_message = f"looking round, {math.degrees(error):+.0f} deg"
                return Status.RUNNING
            self.headings.pop(0)
        self.track.missing += 1
        if self.track.missing < self.config.reacquire_frames:
            self.feedback_message = f"not in view ({self.track.missing} frames)"
            return Status.RUNNING
        self._reject()
        self.feedback_message = "looked round, the object is not in view"
        return Status.FAILURE


class DetourPlanned(py_trees.behaviour.Behaviour):
    """SUCCESS when the approach has planned a detour (``/approach/detour``), else FAILURE."""

    def __init__(self, name: str = "DetourPlanned") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.DETOUR, access=Access.READ)

    def update(self) -> Status:
        """See the class docstring."""
        plan = self.bb.get(keys.DETOUR) if self.bb.exists(keys.DETOUR) else None
        self.feedback_message = "no detour" if plan is None else f"to the {plan.side.name.lower()}"
        return Status.SUCCESS if plan is not None else Status.FAILURE
