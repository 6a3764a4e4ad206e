"""One frame against the imagined object: proposals, colour filter, similarity, best box.

This is the per-frame work of the search (the paper's Algorithms 3 and 4 together): propose
boxes, keep those that carry the imagined colours and that the laser shows to be of a size a
fruit can have, score the kept crops against the imagined images, and accept the best one if
its score reaches the threshold. Plain data in and out; the similarity model is passed in.

The score. The paper's deep similarity alone hardly tells the described fruit's box from
the other boxes that pass the colour filter (the GAN's 64x64 pictures and the crops share
colour and roundness, and little else the CNN weighs), so two things are added:
- both sides are compared with their backgrounds painted neutral (the object's pixels from
  k-means, as for the dominant colours), cut to the object and set in a square at its own
  aspect (:func:`perception.similarity.framed_on_neutral`), so that a banana is neither a
  fleck in the GAN's picture nor stretched three-fold by the network's square input;
- the colour distributions of the two objects are compared (Bhattacharyya coefficient of
  Lab histograms).
The score is the geometric mean of the two: a box must both carry the imagined object's
colours in their proportions and look like it to the CNN, so neither an orange cushion (right
colour, wrong shape) nor a red apple (fruit-like, wrong colour) scores as an orange.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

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
    ColourMatch,
    ProposalConfig,
    colour_mask,
    coloured_proposals,
    filter_by_colour,
    propose_boxes,
)
from perception.similarity import DeepSimilarity, framed_on_neutral


@dataclass(frozen=True)
class MatchConfig:
    """Settings of the per-frame match.

    Attributes:
        threshold: Smallest score for a match; None: the reference's own (an imagined
            object's is :data:`IMAGINED_THRESHOLD`, where its choice is explained).
        crop_margin: Share of the box side added on each side of a crop (context helps the
            CNN, as the imagined images show the fruit with some background).
        max_crops: Most crops scored per frame (the kept boxes with the best colour ratio).
        max_crops_unfiltered: Most crops scored per frame for a reference with no colours
            (the closed-set detector sees every proposal of a plausible size).
        proposals: Proposal settings.
        colour_proposals: Add the boxes of the blobs of imagined colour to the edge
            proposals (perception.proposals.coloured_proposals); a reference with no
            colours has edge proposals alone.
        colours: Colour filter settings.
        size: The sizes the object can have; boxes the laser shows to be too large or too
            small are dropped before they are scored (when the caller gives their extents).
    """

    threshold: float | None = None
    crop_margin: float = 0.15
    max_crops: int = 8
    max_crops_unfiltered: int = 32
    proposals: ProposalConfig = field(default_factory=ProposalConfig)
    colour_proposals: bool = True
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

IMAGINED_THRESHOLD = 0.30
"""An imagined object's match threshold: the right fruit seen from a room's goal point scores
above it, most other boxes below; a turn sees a fruit in several frames, and a false box must
pass in one. Precision and recall per box at it: ``benchmarks/perception.py``; the
measurements behind it: docs/experiment-log.md."""


@dataclass(frozen=True)
class Scores:
    """A crop's scores against a reference.

    Attributes:
        score: The match score, compared with the threshold.
        similarity: Deep similarity (imagined objects), or the class probability.
        colour_agreement: Colour-histogram agreement (imagined objects), else 0.
    """

    score: float
    similarity: float
    colour_agreement: float = 0.0


class Reference(Protocol):
    """What a search scores boxes against: an imagined object, or a closed-set class."""

    @property
    def colours(self) -> Sequence[Colour] | None:
        """The colour filter's colours; None: no colour filter."""
        ...

    @property
    def threshold(self) -> float:
        """Smallest score of a match."""
        ...

    def score(self, crops: Sequence[NDArray[np.uint8]]) -> list[Scores]:
        """Scores of each crop."""
        ...


@dataclass(frozen=True)
class Imagined:
    """The imagined object as the search compares boxes with it, computed once per command.

    Attributes:
        colours: Dominant colours over the imagined images (:func:`imagined_colours`).
        features: (N, 1280) deep features of the imagined objects on a neutral background.
        histograms: (N, ...) Lab histograms of the imagined objects' pixels.
        similarity: The deep-similarity model that made the features.
        threshold: Smallest score of a match.
    """

    colours: list[Colour]
    features: NDArray[np.float32]
    histograms: NDArray[np.float32]
    similarity: DeepSimilarity = field(repr=False, compare=False)
    threshold: float = IMAGINED_THRESHOLD

    @classmethod
    def from_images(cls, images: Sequence[NDArray[np.uint8]], similarity: DeepSimilarity,
                    threshold: float = IMAGINED_THRESHOLD) -> Imagined:
        """The reference of these imagined images.

        Raises:
            ValueError: If no image is given.
        """
        if len(images) == 0:
            raise ValueError("no imagined image to search for")
        masks = [object_mask(image)[0] for image in images]
        features = similarity.features([framed_on_neutral(im, m) for im, m in
                                        zip(images, masks, strict=True)])
        histograms = np.stack([lab_histogram(im, m) for im, m in
                               zip(images, masks, strict=True)])
        return cls(imagined_colours(images), features, histograms, similarity, threshold)

    def score(self, crops: Sequence[NDArray[np.uint8]]) -> list[Scores]:
        """Geometric mean of the deep similarity and the colour agreement of each crop."""
        masks = [object_mask(crop)[0] for crop in crops]
        deep = self.similarity.similarity_to_features(
            self.features, [framed_on_neutral(c, m) for c, m in zip(crops, masks, strict=True)])
        out = []
        for crop, mask, sim in zip(crops, masks, deep, strict=True):
            hist = lab_histogram(crop, mask)
            agreement = float(np.mean([histogram_agreement(hist, r) for r in self.histograms]))
            out.append(Scores(float(np.sqrt(max(0.0, float(sim)) * agreement)), float(sim),
                              agreement))
        return out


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


def score_frame(rgb: NDArray[np.uint8], reference: Reference,
                config: MatchConfig | None = None,
                extent_of: Callable[[Box], Extent | None] | None = None) -> list[Candidate]:
    """The frame's colour-filtered, plausibly sized boxes scored against the imagined images.

    Args:
        rgb: (H, W, 3) uint8 frame.
        reference: What to score boxes against: the imagined object
            (:meth:`Imagined.from_images`) or a closed-set class.
        config: Settings.
        extent_of: A box's size in the world (see perception.geometry.box_extent); boxes
            ``config.size`` does not admit are dropped. Without it no box is dropped by size.

    Returns:
        The scored candidates, best first.
    """
    config = config or MatchConfig()
    colours = reference.colours
    if colours is None:
        boxes = propose_boxes(rgb, config.proposals)
        kept, limit = [ColourMatch(b, 0.0) for b in boxes], config.max_crops_unfiltered
    else:
        mask = colour_mask(rgb, colours, config.colours)  # once, for blobs and filter
        boxes = (coloured_proposals(rgb, colours, config.proposals, config.colours, mask=mask)
                 if config.colour_proposals else propose_boxes(rgb, config.proposals))
        kept = filter_by_colour(rgb, boxes, colours, config.colours, mask=mask)
        limit = config.max_crops
    extents = [None if extent_of is None else extent_of(m.box) for m in kept]
    sized = [(m, e) for m, e in zip(kept, extents, strict=True)
             if config.size.admits(e)][:limit]
    if not sized:
        return []
    h, w = rgb.shape[:2]
    crops = [_padded(m.box, config.crop_margin, w, h).crop(rgb) for m, _ in sized]
    out = [Candidate(match.box, match.ratio, s.score, s.similarity, s.colour_agreement, extent)
           for (match, extent), s in zip(sized, reference.score(crops), strict=True)]
    return sorted(out, key=lambda c: -c.score)


def threshold_of(reference: Reference, config: MatchConfig) -> float:
    """The match threshold: the settings' override, else the reference's own."""
    return reference.threshold if config.threshold is None else config.threshold


def best_match(candidates: Sequence[Candidate], threshold: float) -> Candidate | None:
    """The best candidate if it reaches the threshold, else None."""
    if candidates and candidates[0].score >= threshold:
        return candidates[0]
    return None
