"""Single-object tracking for the approach (the paper's Algorithm 5): OpenCV's CSRT.

CSRT (Lukezic et al., "Discriminative Correlation Filter with Channel and Spatial
Reliability", CVPR 2017) exists only in ``opencv-contrib-python-headless``. The wrapper takes
and returns :class:`perception.proposals.Box` and says "lost" as ``None``: when CSRT reports a
failure, or when its box leaves the frame or changes size implausibly between two updates.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.proposals import Box


@dataclass(frozen=True)
class TrackerConfig:
    """Settings.

    Attributes:
        max_scale_change: Largest factor by which the box area may change in one update.
        min_inside: Smallest share of the box that must lie inside the frame.
        scale: Frames are resized by this factor before CSRT sees them (its cost grows with
            the pixels).
        min_side_px: Smallest side of the box CSRT starts on, in its (scaled) pixels: a
            thinner box is widened about its centre (CSRT fails on a patch a few pixels
            high, as a far banana's box from a magnified frame becomes at zoom 1).
    """

    max_scale_change: float = 1.8
    min_inside: float = 0.5
    scale: float = 0.5
    min_side_px: int = 8


class Tracker:
    """CSRT on RGB frames: ``start(frame, box)``, then ``update(frame) -> Box | None``."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._tracker: cv2.Tracker | None = None
        self._last: Box | None = None
        self._started = False

    @property
    def box(self) -> Box | None:
        """The last box tracked, or None before ``start`` or once lost."""
        return self._last

    def start(self, rgb: NDArray[np.uint8], box: Box) -> None:
        """Begin tracking ``box`` in ``rgb``.

        Raises:
            ValueError: If the box is empty or outside the frame.
        """
        h, w = rgb.shape[:2]
        if box.w < 2 or box.h < 2 or box.x < 0 or box.y < 0 or box.x + box.w > w \
                or box.y + box.h > h:
            raise ValueError(f"box {box.as_tuple()} is empty or leaves the {w}x{h} frame")
        self._tracker = cv2.TrackerCSRT.create()
        k = self.config.scale
        small = _widened(Box(round(box.x * k), round(box.y * k), max(2, round(box.w * k)),
                             max(2, round(box.h * k))), self.config.min_side_px,
                         round(w * k), round(h * k))
        self._tracker.init(self._prepare(rgb), small.as_tuple())
        self._last = Box(*(round(v / k) for v in small.as_tuple()))  # what CSRT tracks
        self._started = True

    def update(self, rgb: NDArray[np.uint8]) -> Box | None:
        """The object's box in this frame, or None if it is lost (until the next ``start``).

        Raises:
            RuntimeError: If called before ``start``.
        """
        if not self._started:
            raise RuntimeError("Tracker.update before Tracker.start")
        if self._tracker is None:
            return None
        ok, rect = self._tracker.update(self._prepare(rgb))
        k = self.config.scale
        box = Box(*(round(v / k) for v in rect)) if ok else None
        if box is not None and not self._plausible(box, rgb.shape[1], rgb.shape[0]):
            box = None
        if box is None:
            self._tracker = None
        self._last = box
        return box

    def _prepare(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
        if self.config.scale == 1.0:
            return np.asarray(bgr, dtype=np.uint8)
        return np.asarray(cv2.resize(bgr, None, fx=self.config.scale, fy=self.config.scale,
                                     interpolation=cv2.INTER_AREA), dtype=np.uint8)

    def _plausible(self, box: Box, width: int, height: int) -> bool:
        if box.w < 2 or box.h < 2:
            return False
        ix = max(0, min(box.x + box.w, width) - max(box.x, 0))
        iy = max(0, min(box.y + box.h, height) - max(box.y, 0))
        if ix * iy < self.config.min_inside * box.area:
            return False
        last = self._last
        if last is not None:
            change = box.area / max(1, last.area)
            limit = self.config.max_scale_change
            if not 1 / limit <= change <= limit:
                return False
        return True


def _widened(box: Box, min_side: int, width: int, height: int) -> Box:
    """The box grown about its centre to ``min_side`` per side, kept inside the frame."""
    w, h = min(width, max(box.w, min_side)), min(height, max(box.h, min_side))
    cx, cy = box.x + box.w / 2, box.y + box.h / 2
    x = int(min(max(0, round(cx - w / 2)), width - w))
    y = int(min(max(0, round(cy - h / 2)), height - h))
    return Box(x, y, w, h)
