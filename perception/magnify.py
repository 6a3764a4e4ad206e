"""The magnified frames of Algorithm 2's second turn.

Choice: the robot interface renders a narrower field of view (``Robot.camera(zoom)``, the
simulator's optical zoom), because that gives zoom times more pixels on a distant fruit than
the first turn saw, which is the point of a second look; a centre crop scaled up only
repeats the same pixels larger, and proposals and similarity gain nothing from it. The
frame's intrinsics carry the narrower FOV, so bearings from box centres stay right.

A robot whose camera cannot zoom can use :func:`centre_zoom` (digital zoom) instead; it
returns the intrinsics the enlarged frame has, so the rest of the pipeline is unchanged.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

MAGNIFY_ZOOM = 2.0
"""Zoom of the magnified turn: half the field of view (80 -> 45 degrees)."""


def zoomed_hfov_deg(hfov_deg: float, zoom: float) -> float:
    """The horizontal FOV of a pinhole camera whose focal length is ``zoom`` times longer."""
    if zoom < 1:
        raise ValueError(f"zoom {zoom}: must be >= 1")
    return math.degrees(2 * math.atan(math.tan(math.radians(hfov_deg) / 2) / zoom))


def centre_zoom(rgb: NDArray[np.uint8], zoom: float) -> NDArray[np.uint8]:
    """Digital zoom: the centre 1/zoom of the frame, scaled back to the frame's size.

    The result has the FOV :func:`zoomed_hfov_deg` gives, at the same resolution.
    """
    if zoom < 1:
        raise ValueError(f"zoom {zoom}: must be >= 1")
    h, w = rgb.shape[:2]
    cw, ch = max(1, round(w / zoom)), max(1, round(h / zoom))
    x0, y0 = (w - cw) // 2, (h - ch) // 2
    crop = np.ascontiguousarray(rgb[y0:y0 + ch, x0:x0 + cw])
    return np.asarray(cv2.resize(crop, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.uint8)
