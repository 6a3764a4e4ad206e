"""One frame against the imagined object: proposals, colour filter, similarity, best box.

This is the per-frame work of the search (the paper's Algorithms 3 and 4 together): propose
boxes, keep those that carry the imagined colours and that the laser shows to be of a size a
fruit can have, score the kept crops against the imagined images, and accept the best one if
its score reaches the threshold. Plain data in and out; the similarity model is passed in.

The score. On the benchmark's rendered frames (benchmarks/perception.py) the paper's deep
similarity alone hardly tells the described fruit's box from the other boxes that pass the
colour filter (ROC AUC 0.55 on seeds 100-103: the GAN's 64x64 pictures and the crops share
colour and roundness, and little else the CNN weighs). Two changes made it useful:
- both sides are compared with their backgrounds painted neutral (the object's pixels from
  k-means, as for the dominant colours), which took the deep similarity to 0.66;
- the colour distributions of the two objects are compared (Bhattacharyya coefficient of
  Lab histograms), 0.82 alone.
The score is the geometric mean of the two: a box must both carry the imagined object's
colours in their proportions and look like it to the CNN, so neither an orange cushion (right
colour, wrong shape) nor a red apple (fruit-like, wrong colour) scores as an orange.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from perception.colours import (
    Colour,
    dominant_colours,
    histogram_agreement,
    lab_histogram,
    object_mask,
)
from perception.geometry import Extent, SizePrior
from perception.proposals import (
    Box,
    ColourFilterConfig,
    ProposalConfig,
    filter_by_colour,
    propose_boxes,
)
from perception.similarity import DeepSimilarity, on_neutral


@dataclass(frozen=True)
class MatchConfig:
    """Settings of the per-frame match.

    Attributes:
        threshold: Smallest score for a match. A search scores dozens of frames per turn
            and stops at the first box over the threshold, so precision per box matters
            more than recall: on the benchmark's frames (seeds 100-103, then 104-107 to
            check) 0.40 keeps 0.86 (0.81) of the boxes it accepts right and accepts 0.43
            of the right boxes, each of which the turn sees in several frames.
        crop_margin: Share of the box side added on each side of a crop (context helps the
            CNN, as the imagined images show the fruit with some background).
        max_crops: Most crops scored per frame (the kept boxes with the best colour ratio).
        proposals: Proposal settings.
        colours: Colour filter settings.
        size: The sizes the object can have; boxes the laser shows to be too large or too
            small are dropped before they are scored (when the caller gives their extents).
    """

    threshold: float = 0.40
    crop_margin: float = 0.15
    max_crops: int = 8
    proposals: ProposalConfig = field(default_factory=ProposalConfig)
    colours: ColourFilterConfig = field(default_factory=ColourFilterConfig)
    size: SizePrior = field(default_factory=SizePrior)


@dataclass(frozen=True)
class Candidate:
    """A scored box.

    Attributes:
        box: The box in the frame it came from.
        colour_ratio: Share of its pixels carrying an imagined colour.
        score: The match score, the geometric mean of the next two.
        similarity: Mean deep similarity of the object to the imagined objects.
        colour_agreement: Mean Bhattacharyya coefficient of its colour histogram to theirs.
        extent: Its size in the world, when the laser told it.
    """

    box: Box
    colour_ratio: float
    score: float
    similarity: float = 0.0
    colour_agreement: float = 0.0
    extent: Extent | None = None

    def describe(self) -> str:
        """One line for feedback messages: score, box and, if known, size and range."""
        text = f"{self.score:.2f} at box {self.box.as_tuple()}"
        if self.extent is not None:
            side = max(self.extent.width_m, self.extent.height_m)
            text += f", {side * 100:.0f} cm at {self.extent.range_m:.1f} m"
        return text


@dataclass(frozen=True)
class Imagined:
    """What the search compares boxes with, computed once per command.

    Attributes:
        colours: Dominant colours over the imagined images (:func:`imagined_colours`).
        features: (N, 1280) deep features of the imagined objects on a neutral background.
        histograms: (N, ...) Lab histograms of the imagined objects' pixels.
    """

    colours: list[Colour]
    features: NDArray[np.float32]
    histograms: NDArray[np.float32]

    @classmethod
    def from_images(cls, images: Sequence[NDArray[np.uint8]], similarity: DeepSimilarity
                    ) -> Imagined:
        """The reference of these imagined images.

        Raises:
            ValueError: If no image is given.
        """
        if len(images) == 0:
            raise ValueError("no imagined image to search for")
        masks = [object_mask(image)[0] for image in images]
        features = similarity.features([on_neutral(im, m) for im, m in
                                        zip(images, masks, strict=True)])
        histograms = np.stack([lab_histogram(im, m) for im, m in
                               zip(images, masks, strict=True)])
        return cls(imagined_colours(images), features, histograms)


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


def score_frame(rgb: NDArray[np.uint8], reference: Imagined, similarity: DeepSimilarity,
                config: MatchConfig | None = None,
                extent_of: Callable[[Box], Extent | None] | None = None) -> list[Candidate]:
    """The frame's colour-filtered, plausibly sized boxes scored against the imagined images.

    Args:
        rgb: (H, W, 3) uint8 frame.
        reference: The imagined object (:meth:`Imagined.from_images`).
        similarity: The deep-similarity model.
        config: Settings.
        extent_of: A box's size in the world (see perception.geometry.box_extent); boxes
            ``config.size`` does not admit are dropped. Without it no box is dropped by size.

    Returns:
        The scored candidates, best first.
    """
    config = config or MatchConfig()
    boxes = propose_boxes(rgb, config.proposals)
    kept = filter_by_colour(rgb, boxes, reference.colours, config.colours)
    extents = [None if extent_of is None else extent_of(m.box) for m in kept]
    sized = [(m, e) for m, e in zip(kept, extents, strict=True)
             if config.size.admits(e)][:config.max_crops]
    if not sized:
        return []
    h, w = rgb.shape[:2]
    crops = [_padded(m.box, config.crop_margin, w, h).crop(rgb) for m, _ in sized]
    masks = [object_mask(crop)[0] for crop in crops]
    deep = similarity.similarity_to_features(
        reference.features, [on_neutral(c, m) for c, m in zip(crops, masks, strict=True)])
    out = []
    for (match, extent), crop, mask, sim in zip(sized, crops, masks, deep, strict=True):
        hist = lab_histogram(crop, mask)
        agreement = float(np.mean([histogram_agreement(hist, r) for r in reference.histograms]))
        score = float(np.sqrt(max(0.0, float(sim)) * agreement))
        out.append(Candidate(match.box, match.ratio, score, float(sim), agreement, extent))
    return sorted(out, key=lambda c: -c.score)


def best_match(candidates: Sequence[Candidate], threshold: float) -> Candidate | None:
    """The best candidate if it reaches the threshold, else None."""
    if candidates and candidates[0].score >= threshold:
        return candidates[0]
    return None
