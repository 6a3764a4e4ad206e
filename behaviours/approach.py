"""Algorithm 5: align on the matched box with a CSRT tracker, then drive up to it.

Phases, one per tick:
1. start: the match's box is carried into a plain (zoom 1) frame (a magnified box scales
   about the image centre by 1/zoom) and the tracker starts on it, on the first plain frame
   rendered after a magnified match (not the magnified frame the search left);
2. align: turn towards the side the box is on until its centre is within ``align_px`` of
   the frame's centre column;
3. approach: drive straight (steering gently on the tracked box) until the laser straight
   ahead reads the safe distance;
4. detour, when what the laser stopped at cannot be the tracked object: the box is too
   small for even the smallest fruit at that range (``blocked_margin_m`` of range apart: a
   banana on the floor in front of an orange two metres on), or the laser through the
   middle of the box reads further than straight ahead (``laser_margin_m`` apart: a
   wardrobe's corner beside the line to an apple behind it). The robot turns
   ``detour_deg`` towards the side the laser shows clearer, drives ``detour_m``, turns back
   to its heading, drives on past the obstacle, faces the object's nearest possible place
   on its old line, re-acquires the object by matching (sweeping ``sweep_deg`` to either
   side for it if it is not in view), then aligns and approaches again;
   once (``detours``), after which a stop counts as before;
5. unstick, when the robot is stalled: the odometry says it drove ``stall_m`` while the laser
   ahead came less than ``stall_share`` of that nearer, or, far from the laser's return, while
   hardly a beam of the scan changed (the wheels turn, the robot does not
   move: its base is pressed against a fruit on the floor, below the laser's plane, which
   neither the laser nor, that close, the camera sees). It backs off ``back_m`` and takes
   the detour; stalled again with no detour left, it FAILS without rejecting the place, and
   the tree's second search approaches the object afresh from where the robot is.
If the track is lost close up (the fruit drops out of view under the camera), the laser
carries the last stretch on its nearest return near straight ahead (stopping there, too, if the
base is held); otherwise the behaviour re-acquires the object by matching the next frames
around the last box; after ``reacquire_frames`` frames without it, it FAILS and marks the
match's place as rejected (``/search/rejected``), so that the tree's second search does not
take the same box again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.search import Match, extents_in
from behaviours.sensors import _RobotBehaviour
from perception.geometry import Extent, range_through
from perception.matcher import MatchConfig, score_frame, threshold_of
from perception.proposals import Box
from perception.tracker import Tracker
from sim_world.interface import Frame


@dataclass(frozen=True)
class ApproachConfig:
    """Settings of Algorithm 5.

    Attributes:
        align_px: Centre-column tolerance for the alignment.
        turn_radps: Largest turn rate while aligning.
        turn_gain: Turn rate per pixel of offset (rad/s per px), capped by ``turn_radps``.
        speed_mps: Forward speed of the approach.
        steer_gain: Turn rate per pixel of offset while driving.
        safe_distance_m: Stop when the laser ahead reads this (from the lidar, 1 cm behind
            the base's front). A banana lying along the line of approach has its centre
            0.1 m beyond its end: at 0.25 m that centre was 0.48-0.50 m from the robot's, on
            the 0.5 m that a fetch is scored at (living-room banana seed 224 missed by 2 mm);
            at 0.2 m it is 0.42-0.44 m. A fruit on a table is within reach up to 10 cm in
            from the top's edge (the pedestal is 3 cm inside it).
        blind_m: Once approaching, a lost track within this laser range is not searched
            for: the robot drives the rest on the laser.
        blind_cone_deg: That last stretch, and its stop, go by the nearest return within
            this of straight ahead.
        reacquire_frames: Frames to look for a lost object before failing.
        implausible_frames: Frames in a row whose tracked box the laser shows to be of a
            size the object cannot have (``match.size``) before the track counts as lost
            (a tracker that slid onto a wall or a doorway).
        smallest_m: The smallest fruit's largest side: a box of ``s`` pixels is of an
            object at least ``smallest_m * fx / s`` away.
        blocked_margin_m: The stop is at an obstacle, not the object, when the object's
            size in pixels puts it at least this much further than the laser's range ahead.
        laser_margin_m: The stop is at an obstacle, not the object, when the laser through
            the middle of the object's box reads at least this much further than ahead
            (the beams are precise to a centimetre; a fruit's front and its sides differ
            by a few).
        detour_clear_m: A detour's drive stops short when the laser ahead reads this.
        detour_deg: How far the detour turns off the heading.
        detour_m: How far the detour drives out.
        pass_m: How far beyond the obstacle's range the detour drives along, before it
            turns to face the object's nearest possible place on the old line.
        detours: Detours per approach.
        sweep_deg: After a detour, an object not in view is looked for this far to either side
            of the heading the detour ended on.
        stall_m: Odometry distance over which a stall is judged.
        stall_share: Stalled when the laser ahead came less than this share of the
            odometry's distance nearer.
        stall_within_m: Within this laser range ahead a stall is judged on the range ahead;
            further off, a few degrees of steering move the beams' spot along an oblique
            wall by more than the stretch (a false stall 2.5 m from the wall behind the
            fridge), and it is judged on the whole scan.
        stall_still_m: Further off, a beam whose range changed by less than this over the
            stretch is still (the noise is 1 cm a reading).
        stall_beams: Further off, stalled when fewer beams than this are not still.
        stall_jump_m: Near, not stalled when the range ahead grew by this much or more over
            the stretch (a held robot's range stays).
        back_m: How far a stalled robot backs off before its detour.
        match: Settings of the re-acquisition match.
    """

    align_px: float = 8.0
    turn_radps: float = 0.4
    turn_gain: float = 0.006
    speed_mps: float = 0.2
    steer_gain: float = 0.003
    safe_distance_m: float = 0.2
    blind_m: float = 0.6
    blind_cone_deg: float = 20.0
    reacquire_frames: int = 10
    implausible_frames: int = 3
    smallest_m: float = 0.06
    blocked_margin_m: float = 0.5
    laser_margin_m: float = 0.15
    detour_clear_m: float = 0.375
    detour_deg: float = 60.0
    detour_m: float = 0.45
    pass_m: float = 0.3
    detours: int = 1
    sweep_deg: float = 60.0
    stall_m: float = 0.3
    stall_share: float = 0.3
    stall_within_m: float = 1.0
    stall_still_m: float = 0.08
    stall_beams: int = 5
    stall_jump_m: float = 0.15
    back_m: float = 0.2
    match: MatchConfig = field(default_factory=MatchConfig)


def unzoom(box: Box, zoom: float, width_px: int, height_px: int) -> Box:
    """A box from a frame rendered at ``zoom`` in the coordinates of a zoom-1 frame."""
    cx, cy = width_px / 2.0, height_px / 2.0
    x0 = cx + (box.x - cx) / zoom
    y0 = cy + (box.y - cy) / zoom
    return Box(round(x0), round(y0), max(2, round(box.w / zoom)), max(2, round(box.h / zoom)))


class AlignAndApproach(_RobotBehaviour):
    """Turn onto the matched object and drive to the safe distance.

    Args:
        config: Settings.

    Blackboard variables:
        /search/match [r], /sensors/camera [r], /sensors/scan [r]
        /sensors/odometry [r]: the detour's headings and distances (smooth over a few
            metres, where the localiser's estimate may jump).
        /imagination/reference [r]
        /sensors/camera_request [w]: a plain frame every tick.
        /search/rejected [w]: the match's place, appended when the object was lost.
    """

    def __init__(self, config: ApproachConfig | None = None,
                 name: str = "AlignAndApproach") -> None:
        super().__init__(name)
        self.config = config or ApproachConfig()
        for key in (keys.MATCH, keys.CAMERA, keys.SCAN, keys.REFERENCE, keys.ODOMETRY):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.CAMERA_REQUEST, access=Access.WRITE)
        self.bb.register_key(keys.REJECTED, access=Access.WRITE)
        self.bb.set(keys.REJECTED, [], overwrite=False)
        self.tracker = Tracker()
        self.tracking = False  # False once the track is lost, until it is re-acquired
        self.phase = "start"
        self.box: Box | None = None
        self.missing = 0
        self.implausible = 0
        self.detoured = 0
        self.legs: list[tuple[str, float | tuple[float, float]]] = []
        self.leg_from: tuple[float, float] | None = None
        self.magnified_until_s: float | None = None
        # At a stall stretch's start: odometry x, y; laser ahead; the scan's ranges.
        self.stall_from: tuple[float, float, float, np.ndarray] | None = None
        self.blind = False  # on the last stretch by laser
        self.sweep: list[float] = []  # odometry headings left to look along after a detour

    def initialise(self) -> None:
        """Take the match; the tracker starts on the next plain frame."""
        match: Match | None = self.bb.get(keys.MATCH)
        self.box = None if match is None else unzoom(match.candidate.box, match.zoom,
                                                     match.width_px, match.height_px)
        # A magnified match's own frame is still on the blackboard in the tick the search
        # succeeds; the box is in plain-frame coordinates now, so the tracker waits for a
        # plain frame rendered after it.
        self.magnified_until_s = (match.stamp_s if match is not None and match.zoom != 1.0
                                  else None)
        self.tracker = Tracker()
        self.tracking = False
        self.phase = "start"
        self.missing = 0
        self.implausible = 0
        self.detoured = 0
        self.stall_from = None
        self.blind = False
        self.sweep = []

    def _reacquire(self, frame, laser: bool = True  # type: ignore[no-untyped-def]
                   ) -> Box | None:
        """The good match nearest the last box (with the laser's size check, if ``laser``)."""
        reference = self.bb.get(keys.REFERENCE)
        extents = extents_in(frame, self.bb.get(keys.SCAN)) if laser else None
        candidates = score_frame(frame.rgb, reference, self.config.match, extents)
        threshold = threshold_of(reference, self.config.match)
        good = [c for c in candidates if c.score >= threshold]
        if not good:
            return None
        if self.box is None:
            return good[0].box
        last = self.box.centre
        return min(good, key=lambda c: abs(c.box.centre[0] - last[0])
                   + abs(c.box.centre[1] - last[1])).box

    def update(self) -> Status:
        """RUNNING while aligning and approaching; SUCCESS at the safe distance."""
        if self.box is None and self.phase == "start":
            self.feedback_message = "no match to approach"
            return Status.FAILURE
        self.bb.set(keys.CAMERA_REQUEST, 1.0)
        if self.phase == "detour":
            return self._detour()
        frame = self.bb.get(keys.CAMERA)
        if frame is None:
            self._robot.drive(0.0, 0.0)
            self.feedback_message = "waiting for a frame"
            return Status.RUNNING
        if self.phase == "start" and self.magnified_until_s is not None \
                and frame.stamp_s <= self.magnified_until_s:
            self._robot.drive(0.0, 0.0)
            self.feedback_message = "waiting for a plain frame"
            return Status.RUNNING
        if self.phase == "start":
            self.tracker.start(frame.rgb, self._clip(self.box, frame.rgb))
            self.tracking = True
            self.phase = "align"
            self.feedback_message = f"tracking {self.box.as_tuple()}" if self.box else ""
            return Status.RUNNING
        # A lost track stays lost until re-acquired: a tracker that slid onto a wall keeps
        # reporting boxes there, and those are not the object.
        box = self.tracker.update(frame.rgb) if self.tracking else None
        ahead = self.bb.get(keys.SCAN).ahead_m()
        c = self.config
        if box is None and self.phase == "approach":
            # Close up, the fruit drops out of the camera's view under the tray: the laser,
            # which sees it, carries the last stretch, straight on. It starts on the beams
            # straight ahead and goes on by the nearest return within ``blind_cone_deg``: a
            # fruit a few centimetres off the line slips out of the narrow beams ahead as
            # the robot nears it (green apple seed 304). It does not turn onto that return,
            # which may be a fruit beside the one it aligned on (bedroom seed 224 pressed
            # its base against the orange beside the apple so).
            near_m = self.bb.get(keys.SCAN).ahead_m(math.radians(c.blind_cone_deg))
            if ahead <= c.blind_m or (self.blind and near_m <= c.blind_m):
                if not self.blind:
                    self.stall_from = None  # a stall is judged on this range from here on
                self.blind = True
                if near_m <= c.safe_distance_m:
                    self._robot.drive(0.0, 0.0)
                    self.feedback_message = f"stopped {near_m:.2f} m from the object (by laser)"
                    return Status.SUCCESS
                if self._stalled(near_m):
                    # Pressed against something the laser passes over (a fruit beside the
                    # base, a caster on a rug's edge), with the object this near ahead: as
                    # near as it gets (bedroom green apple seed 224 spun its wheels at
                    # 0.19 m until its minute was up).
                    self._robot.drive(0.0, 0.0)
                    self.feedback_message = (f"stalled {near_m:.2f} m from the object on the "
                                             "last stretch: stopped there")
                    return Status.SUCCESS
                self._robot.drive(c.speed_mps / 2, 0.0)
                self.feedback_message = f"last stretch by laser, {near_m:.2f} m"
                return Status.RUNNING
        if box is not None and not self._plausible(box, frame, ahead):
            box = None
            self.tracking = False
        if box is None:
            self._robot.drive(0.0, 0.0)
            found = self._reacquire(frame)
            if found is None and self.sweep:
                return self._sweep_on()
            if found is None:
                self.missing += 1
                self.feedback_message = f"lost the object ({self.missing} frames)"
                if self.missing >= self.config.reacquire_frames:
                    self._reject()
                    return Status.FAILURE
                return Status.RUNNING
            self.tracker.start(frame.rgb, self._clip(found, frame.rgb))
            self.tracking = True
            self.sweep = []
            box = found
        self.missing = 0
        self.box = box
        offset_px = box.centre[0] - frame.intrinsics.cx_px  # > 0: right of centre
        if self.phase == "align":
            if abs(offset_px) <= c.align_px:
                self.phase = "approach"
            else:
                w = -max(-c.turn_radps, min(c.turn_radps, c.turn_gain * offset_px))
                self._robot.drive(0.0, w)
                self.stall_from = None  # a stall is judged on a stretch of driving
                self.feedback_message = f"aligning, {offset_px:+.0f} px off centre"
                return Status.RUNNING
        if ahead <= c.safe_distance_m:
            self._robot.drive(0.0, 0.0)
            beyond = (self._object_beyond(frame, box, ahead) if self.detoured < c.detours
                      else None)
            if beyond is not None:
                self._start_detour(ahead, beyond)
                return Status.RUNNING
            self.feedback_message = f"stopped {ahead:.2f} m from the object"
            return Status.SUCCESS
        if self._stalled(ahead):
            self._robot.drive(0.0, 0.0)
            if self.detoured >= c.detours:
                self.feedback_message = (f"stalled {ahead:.2f} m from the laser's return "
                                         "again, no detour left")
                return Status.FAILURE
            # What stops it is at its base: the way round passes it ``pass_m`` on, and the
            # object is no further than the laser's return.
            way = self._start_detour(0.0, ahead, back_m=c.back_m)
            self.feedback_message = (f"stalled: the wheels drove on, the laser ahead stayed at "
                                     f"{ahead:.2f} m: back off and detour to the {way}")
            return Status.RUNNING
        w = -max(-c.turn_radps, min(c.turn_radps, c.steer_gain * offset_px))
        self._robot.drive(c.speed_mps, w)
        self.feedback_message = f"approaching, laser {ahead:.2f} m, {offset_px:+.0f} px"
        return Status.RUNNING

    def _stalled(self, ahead_m: float) -> bool:
        """Whether the odometry drove ``stall_m`` while the robot, by its laser, did not.

        Judged over successive stretches of ``stall_m`` of the approach's driving. With the
        laser ahead within ``stall_within_m``: it came less than ``stall_share`` of the
        stretch nearer, and grew by less than ``stall_jump_m`` (a range ahead that jumps
        further because what was ahead left the beams is no stall: bedroom green apple seed
        225 backed off from an orange it was passing). Further off, where a few degrees
        of steering move the beams' spot along an oblique wall by more than the stretch:
        fewer than ``stall_beams`` beams of the whole scan changed by over ``stall_still_m``
        (a robot that drives, or turns, changes many; one held by something beside its base
        changes none but by noise: bedroom green apple seed 225 spun its wheels 1.1 m from
        the laser's return for its whole minute).
        """
        c = self.config
        x, y, _ = self._odometry()
        ranges = self.bb.get(keys.SCAN).ranges_m
        if self.stall_from is None:
            self.stall_from = (x, y, ahead_m, ranges.copy())
            return False
        x0, y0, ahead0, ranges0 = self.stall_from
        moved = math.dist((x, y), (x0, y0))
        if moved < c.stall_m:
            return False
        self.stall_from = None
        if ahead_m <= c.stall_within_m and ahead0 <= c.stall_within_m:
            return (ahead0 - ahead_m < c.stall_share * moved
                    and ahead_m - ahead0 < c.stall_jump_m)
        return int(np.count_nonzero(np.abs(ranges - ranges0) > c.stall_still_m)) < c.stall_beams

    def _object_beyond(self, frame: Frame, box: Box, ahead_m: float) -> float | None:
        """How far the object in ``box`` is, if what the laser stopped at cannot be it.

        Two tests. Its size in pixels: the tracker's box is widened to its smallest side
        (16 px), so the object's size is taken from the match in this frame nearest the
        tracked box (without the laser's size check, which measures the object at the
        obstacle's range); even the smallest fruit of that size is ``blocked_margin_m``
        beyond the stop. Not with the box at the frame's edge: a fruit passing out of view
        under the camera is cut, not small. And the laser's range through the middle of
        the tracked box, where the box is of a fruit's size at that range: it reads
        ``laser_margin_m`` beyond the stop when an obstacle beside the line of approach (a
        wardrobe's corner) stops the robot by the beams straight ahead while the beams
        through the object's box pass it. The larger estimate of those that pass; None
        when neither does.
        """
        c = self.config
        k = frame.intrinsics
        h, w = frame.rgb.shape[:2]
        estimates = []
        found = self._reacquire(frame, laser=False)
        if found is not None:
            x, y = found.centre
            if not (box.x <= x <= box.x + box.w and box.y <= y <= box.y + box.h):
                found = None
        at_edge = box.x <= 1 or box.y <= 1 or box.x + box.w >= w - 1 or box.y + box.h >= h - 1
        if found is not None and not at_edge:
            least = c.smallest_m * k.fx_px / max(found.w, found.h)
            if least - ahead_m >= c.blocked_margin_m:
                estimates.append(least)
        sized = found or box
        scan = self.bb.get(keys.SCAN)
        through = range_through(sized, k.fx_px, k.cx_px, scan.angles_rad, scan.ranges_m)
        if through is not None and through - ahead_m >= c.laser_margin_m:
            extent = Extent(through, sized.w * through / k.fx_px, sized.h * through / k.fy_px)
            # A box cut by the frame's edge is smaller than its object, not larger.
            if c.match.size.admits(extent) or (
                    at_edge and max(extent.width_m, extent.height_m) <= c.match.size.max_m):
                estimates.append(through)
        return max(estimates, default=None)

    def _start_detour(self, ahead_m: float, beyond_m: float, back_m: float = 0.0) -> str:
        """Plan the way round; returns the side it goes ("left" or "right").

        Back ``back_m`` first (a stalled robot), out to the clearer side, along past the
        obstacle, then face the object's nearest possible place on the old line of approach.
        """
        c = self.config
        scan = self.bb.get(keys.SCAN)
        # The clearer side: the larger of the nearest returns 20-90 degrees left and right.
        clear = []
        for sign in (1.0, -1.0):
            off = scan.angles_rad * sign
            sector = (off >= math.radians(20.0)) & (off <= math.pi / 2)
            clear.append(float(np.min(scan.ranges_m[sector], initial=scan.range_max_m)))
        side = 1.0 if clear[0] >= clear[1] else -1.0
        x, y, yaw = self._odometry()
        reach = max(beyond_m, ahead_m + c.laser_margin_m)
        self.legs = [("turn", yaw + side * math.radians(c.detour_deg)), ("drive", c.detour_m),
                     ("turn", yaw), ("drive", ahead_m + c.pass_m),
                     ("face", (x + reach * math.cos(yaw), y + reach * math.sin(yaw)))]
        if back_m > 0.0:
            self.legs.insert(0, ("back", back_m))
        self.leg_from = None
        self.stall_from = None
        self.blind = False
        self.detoured += 1
        self.phase = "detour"
        way = "left" if side > 0 else "right"
        self.feedback_message = (f"blocked {ahead_m:.2f} m ahead, the object is {beyond_m:.1f} m "
                                 f"or more away: detour to the {way}")
        return way

    def _detour(self) -> Status:
        """One tick of the detour's legs; then re-acquire the object and align again."""
        c = self.config
        x, y, yaw = self._odometry()
        while self.legs:
            kind, goal = self.legs[0]
            if kind in ("drive", "back"):
                assert isinstance(goal, float)
                if self.leg_from is None:
                    self.leg_from = (x, y)
                done = math.dist((x, y), self.leg_from)
                clear = (kind == "back"
                         or self.bb.get(keys.SCAN).ahead_m() > c.detour_clear_m)
                if done < goal and clear:
                    self._robot.drive(c.speed_mps * (1.0 if kind == "drive" else -1.0), 0.0)
                    self.feedback_message = f"detour, {kind} {done:.2f} of {goal:.2f} m"
                    return Status.RUNNING
                self.leg_from = None
            else:
                heading = (goal if isinstance(goal, float)
                           else math.atan2(goal[1] - y, goal[0] - x))
                error = math.remainder(heading - yaw, math.tau)
                if abs(error) > math.radians(3.0):
                    self._robot.drive(0.0, max(-c.turn_radps, min(c.turn_radps, 2.0 * error)))
                    self.feedback_message = f"detour, turning {math.degrees(error):+.0f} deg"
                    return Status.RUNNING
            self._robot.drive(0.0, 0.0)
            self.legs.pop(0)
        # Look for the object afresh: the tracker's template is of the old view. The legs
        # went by the odometry, which a stall before them leaves wrong (wheels that spun
        # while the base was held; kitchen orange seed 221 faced 70 degrees off its
        # orange): if the object is not in the first frame, sweep the heading for it.
        self.phase = "align"
        self.tracking = False
        s = math.radians(c.sweep_deg)
        self.sweep = [yaw + s, yaw - s, yaw]
        self.feedback_message = "detour done, looking for the object"
        return Status.RUNNING

    def _sweep_on(self) -> Status:
        """One tick of the sweep after a detour: turn towards its next heading."""
        c = self.config
        _, _, yaw = self._odometry()
        while self.sweep:
            error = math.remainder(self.sweep[0] - yaw, math.tau)
            if abs(error) > math.radians(3.0):
                self._robot.drive(0.0, max(-c.turn_radps, min(c.turn_radps, 2.0 * error)))
                self.feedback_message = (f"looking for the object, turning "
                                         f"{math.degrees(error):+.0f} deg")
                return Status.RUNNING
            self.sweep.pop(0)
        self._robot.drive(0.0, 0.0)
        self.feedback_message = "looked round, the object is not in view"
        return Status.RUNNING

    def _odometry(self) -> tuple[float, float, float]:
        odo = self.bb.get(keys.ODOMETRY)
        return float(odo.x_m), float(odo.y_m), float(odo.yaw_rad)

    def _reject(self) -> None:
        match: Match | None = self.bb.get(keys.MATCH)
        if match is not None and match.position_xy is not None:
            self.bb.set(keys.REJECTED, [*self.bb.get(keys.REJECTED), match.position_xy])
            x, y = match.position_xy
            self.feedback_message += f"; ({x:.2f}, {y:.2f}) rejected"

    def _plausible(self, box: Box, frame, ahead_m: float) -> bool:  # type: ignore[no-untyped-def]
        """False once the tracked box has been of an impossible size for some frames."""
        extents = extents_in(frame, self.bb.get(keys.SCAN))
        if extents is None or ahead_m <= self.config.blind_m:
            self.implausible = 0
            return True
        if self.config.match.size.admits(extents(box)):
            self.implausible = 0
            return True
        self.implausible += 1
        if self.implausible < self.config.implausible_frames:
            return True
        self.implausible = 0
        return False

    @staticmethod
    def _clip(box: Box | None, rgb) -> Box:  # type: ignore[no-untyped-def]
        assert box is not None
        h, w = rgb.shape[:2]
        x0, y0 = max(0, min(box.x, w - 2)), max(0, min(box.y, h - 2))
        return Box(x0, y0, max(2, min(box.w, w - x0)), max(2, min(box.h, h - y0)))

    def terminate(self, new_status: Status) -> None:
        """Stop the wheels however it ended."""
        if self.robot is not None:
            self.robot.drive(0.0, 0.0)
