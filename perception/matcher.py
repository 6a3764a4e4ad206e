"""One frame against the imagined object: proposals, colour filter, similarity, best box.

This is the per-frame work of the search (the paper's Algorithms 3 and 4 together): propose
boxes, keep those that carry the imagined colours, score the kept crops by deep similarity to
the imagined images, and accept the best one if its score reaches the threshold. Plain data in
and out; the similarity model is passed in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from perception.colours import Colour, dominant_colours
from perception.proposals import (
    Box,
    ColourFilterConfig,
    ProposalConfig,
    filter_by_colour,
    propose_boxes,
)
from perception.similarity import DeepSimilarity


@dataclass(frozen=True)
class MatchConfig:
    """Settings of the per-frame match.

    Attributes:
        threshold: Smallest similarity for a match. On 69 rendered frames
            (benchmarks/perception.py) right boxes score 0.37 median and other kept boxes
            0.35; the best per-box F1 is at 0.25 (0.64), but a search scores dozens of
            frames per turn and stops at the first box over the threshold, so it uses the
            stricter 0.36 (the F1 optimum before the colour filter was tightened).
        crop_margin: Share of the box side added on each side of a crop (context helps the
            CNN, as the imagined images show the fruit with some background).
        max_crops: Most crops scored per frame (the kept boxes with the best colour ratio).
        proposals: Proposal settings.
        colours: Colour filter settings.
    """

    threshold: float = 0.36
    crop_margin: float = 0.15
    max_crops: int = 8
    proposals: ProposalConfig = field(default_factory=ProposalConfig)
    colours: ColourFilterConfig = field(default_factory=ColourFilterConfig)


@dataclass(frozen=True)
class Candidate:
    """A scored box.

    Attributes:
        box: The box in the frame it came from.
        colour_ratio: Share of its pixels carrying an imagined colour.
        score: Mean deep similarity to the imagined images.
    """

    box: Box
    colour_ratio: float
    score: float


def imagined_colours(images: Sequence[NDArray[np.uint8]], merge_distance: float = 12.0
                     ) -> list[Colour]:
    """Dominant colours over several imagined images, most common first.

    Each image's colours count with 1/len(images) of their share; colours of different
    images closer than ``merge_distance`` in Lab are merged (shares added, means weighted),
    so a colour all the pictures agree on carries the weight of all of them.
    """
    pooled = sorted((Colour(c.rgb, c.lab, c.share / len(images)) for image in images
                     for c in dominant_colours(image)), key=lambda c: -c.share)
    merged: list[Colour] = []
    for colour in pooled:
        for i, m in enumerate(merged):
            if float(np.linalg.norm(np.subtract(m.lab, colour.lab))) < merge_distance:
                merged[i] = _mix(m, colour)
                break
        else:
            merged.append(colour)
    return sorted(merged, key=lambda c: -c.share)


def _mix(a: Colour, b: Colour) -> Colour:
    """Two colours as one, weighted by their shares."""
    total = a.share + b.share

    def mean(x: tuple[float, float, float], y: tuple[float, float, float]
             ) -> tuple[float, float, float]:
        r, g, bl = ((a.share * p + b.share * q) / total for p, q in zip(x, y, strict=True))
        return r, g, bl

    return Colour(mean(a.rgb, b.rgb), mean(a.lab, b.lab), total)


def _padded(box: Box, margin: float, width: int, height: int) -> Box:
    dx, dy = round(box.w * margin), round(box.h * margin)
    x0, y0 = max(0, box.x - dx), max(0, box.y - dy)
    x1, y1 = min(width, box.x + box.w + dx), min(height, box.y + box.h + dy)
    return Box(x0, y0, x1 - x0, y1 - y0)


def score_frame(rgb: NDArray[np.uint8], colours: Sequence[Colour],
                reference: NDArray[np.float32], similarity: DeepSimilarity,
                config: MatchConfig | None = None) -> list[Candidate]:
    """The frame's colour-filtered boxes scored against the imagined images, best first.

    Args:
        rgb: (H, W, 3) uint8 frame.
        colours: The imagined images' dominant colours (:func:`imagined_colours`).
        reference: Similarity features of the imagined images.
        similarity: The deep-similarity model.
        config: Settings.
    """
    config = config or MatchConfig()
    boxes = propose_boxes(rgb, config.proposals)
    kept = filter_by_colour(rgb, boxes, colours, config.colours)[:config.max_crops]
    if not kept:
        return []
    h, w = rgb.shape[:2]
    crops = [_padded(m.box, config.crop_margin, w, h).crop(rgb) for m in kept]
    scores = similarity.similarity_to_features(reference, crops)
    out = [Candidate(m.box, m.ratio, float(s)) for m, s in zip(kept, scores, strict=True)]
    return sorted(out, key=lambda c: -c.score)


def best_match(candidates: Sequence[Candidate], threshold: float) -> Candidate | None:
    """The best candidate if it reaches the threshold, else None."""
    if candidates and candidates[0].score >= threshold:
        return candidates[0]
    return None
