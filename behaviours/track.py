"""The object an approach follows across frames: CSRT between matches, refound by matching.

Shared by the approach's behaviours through ``/approach/track``: the tracker follows the box
from frame to frame; a box the laser shows to be of a size the object cannot have for a few
frames running counts as lost (a tracker that slid onto a wall); a lost object is looked for
again by matching the frame against the imagined object, nearest its last box.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from perception.geometry import extents_in
from perception.matcher import MatchConfig, Reference, score_frame, threshold_of
from perception.proposals import Box
from perception.tracker import Tracker
from sim_world.interface import CameraIntrinsics, Frame, LaserScan


@dataclass(frozen=True)
class TrackConfig:
    """Settings.

    Attributes:
        blind_m: Within this laser range ahead the size check is off (close up the box is
            cut by the frame's edge).
        implausible_frames: Frames in a row of an impossible size before the track is lost.
        match: Settings of the refinding match (its size prior is the size check's).
    """

    blind_m: float = 0.6
    implausible_frames: int = 3
    match: MatchConfig = field(default_factory=MatchConfig)


@dataclass(frozen=True)
class Sighting:
    """The box an approach last followed the object in.

    With the frame's camera, the pose estimate and the laser's nearest return in the box's
    bearings (None: none there).
    """

    box: Box
    intrinsics: CameraIntrinsics
    pose: tuple[float, float, float]
    laser_range_m: float | None


class FollowedObject:
    """The tracked object: ``start``, then ``follow`` each frame, ``refind`` when lost.

    Args:
        reference: What the object looks like (the imagined object).
        config: Settings.
    """

    def __init__(self, reference: Reference, config: TrackConfig) -> None:
        self.reference = reference
        self.config = config
        self.tracker = Tracker()
        self.box: Box | None = None  # the last box it was seen in
        self.tracking = False  # False once lost, until refound
        self.missing = 0  # frames in a row the refinding found nothing
        self._implausible = 0
        self._stamp_s: float | None = None
        self.sighting: Sighting | None = None  # the last frame it was followed in, for reach

    def start(self, frame: Frame, box: Box) -> None:
        """Track ``box`` (clipped to the frame) from this frame on."""
        h, w = frame.rgb.shape[:2]
        x0, y0 = max(0, min(box.x, w - 2)), max(0, min(box.y, h - 2))
        clipped = Box(x0, y0, max(2, min(box.w, w - x0)), max(2, min(box.h, h - y0)))
        self.tracker.start(frame.rgb, clipped)
        self.box, self.tracking, self.missing = box, True, 0
        self._stamp_s = frame.stamp_s

    def follow(self, frame: Frame, scan: LaserScan) -> Box | None:
        """The object's box in this frame, or None while it is lost (once per frame)."""
        if frame.stamp_s == self._stamp_s:
            return self.box if self.tracking else None
        self._stamp_s = frame.stamp_s
        box = self.tracker.update(frame.rgb) if self.tracking else None
        if box is not None and not self._plausible(box, frame, scan):
            box = None
        if box is None:
            self.tracking = False
            return None
        self.box = box
        return box

    def refind(self, frame: Frame, scan: LaserScan | None) -> Box | None:
        """The frame's good match nearest the last box (sized by ``scan`` if given)."""
        extents = extents_in(frame.intrinsics, scan) if scan is not None else None
        candidates = score_frame(frame.rgb, self.reference, self.config.match, extents)
        threshold = threshold_of(self.reference, self.config.match)
        good = [c for c in candidates if c.score >= threshold]
        if not good:
            return None
        if self.box is None:
            return good[0].box
        lx, ly = self.box.centre
        return min(good, key=lambda c: abs(c.box.centre[0] - lx) + abs(c.box.centre[1] - ly)).box

    def refind_and_start(self, frame: Frame, scan: LaserScan) -> Box | None:
        """Refind the lost object and track it again; None (one more missing frame) if not."""
        found = self.refind(frame, scan)
        if found is None:
            self.missing += 1
            return None
        self.start(frame, found)
        return found

    def _plausible(self, box: Box, frame: Frame, scan: LaserScan) -> bool:
        """False once the box has been of an impossible size for some frames."""
        if scan.ahead_m() <= self.config.blind_m or self.config.match.size.admits(
                extents_in(frame.intrinsics, scan)(box)):  # type: ignore[misc]
            self._implausible = 0
            return True
        self._implausible += 1
        if self._implausible < self.config.implausible_frames:
            return True
        self._implausible = 0
        return False
