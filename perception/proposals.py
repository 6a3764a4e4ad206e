"""Box proposals filtered by the imagined object's colours (the paper's Algorithm 3).

1. Proposals: Gaussian blur -> Canny edges (on each colour channel, joined) -> dilation
   (closing gaps in an object's outline) -> external contours -> bounding boxes -> a size and
   shape filter.
2. Colour filter: a pixel carries one of the imagined image's dominant colours
   (:func:`perception.colours.dominant_colours`, background left out) when its CIE LCh hue
   angle is close to the colour's and its chroma in a band around the colour's (shade and
   light colour move lightness and chroma far more than hue); a box is kept when the share of
   such pixels in it reaches a threshold.

Boxes are pixel rectangles (x, y, width, height) in the frame they came from. Reference: the
paper's Algorithm 3; Canny, "A computational approach to edge detection", PAMI 1986; Suzuki
and Abe's border following (OpenCV ``findContours``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.colours import Colour, to_lab


@dataclass(frozen=True)
class Box:
    """An axis-aligned pixel box.

    Attributes:
        x: Left column.
        y: Top row.
        w: Width in pixels.
        h: Height in pixels.
    """

    x: int
    y: int
    w: int
    h: int

    @property
    def area(self) -> int:
        """Pixels covered."""
        return self.w * self.h

    @property
    def centre(self) -> tuple[float, float]:
        """(column, row) of the centre."""
        return self.x + self.w / 2.0, self.y + self.h / 2.0

    def iou(self, other: Box) -> float:
        """Intersection over union."""
        ix = max(0, min(self.x + self.w, other.x + other.w) - max(self.x, other.x))
        iy = max(0, min(self.y + self.h, other.y + other.h) - max(self.y, other.y))
        inter = ix * iy
        union = self.area + other.area - inter
        return inter / union if union else 0.0

    def within(self, width_px: int, height_px: int, margin_px: int = 1) -> bool:
        """Whether the box lies ``margin_px`` or more inside a frame of this size (uncut)."""
        return (self.x >= margin_px and self.y >= margin_px
                and self.x + self.w <= width_px - margin_px
                and self.y + self.h <= height_px - margin_px)

    def crop(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The pixels of the box (a view)."""
        return image[self.y:self.y + self.h, self.x:self.x + self.w]

    def as_tuple(self) -> tuple[int, int, int, int]:
        """(x, y, w, h), as OpenCV takes boxes."""
        return self.x, self.y, self.w, self.h


@dataclass(frozen=True)
class ProposalConfig:
    """Settings of the edge-based proposals.

    The defaults favour the recall of fruit boxes at IoU 0.5 (measured: ``proposal_recall``
    of benchmarks/perception.py).

    Attributes:
        blur_kernel_px: Gaussian blur kernel side (odd).
        canny_low: Canny's lower hysteresis threshold.
        canny_high: Canny's upper hysteresis threshold.
        dilate_px: Side of the square dilation kernel.
        dilate_iterations: Dilation passes.
        min_area_frac: Smallest box, as a share of the frame.
        max_area_frac: Largest box, as a share of the frame.
        max_aspect: Largest ratio of the long side to the short side.
        min_side_px: Shortest side (a crop smaller than this is mostly upsampling noise to
            the similarity network; a fruit 2 m away is still about 10 pixels across).
        max_side_px: Longest side (the longest fruit, an 18 cm banana, is about 70 pixels
            long half a metre away; larger boxes are furniture, walls or doorways).
        retrieval: OpenCV contour retrieval mode (``cv2.RETR_LIST``: nested contours too).
        duplicate_iou: Boxes overlapping an earlier one this much are dropped.
    """

    blur_kernel_px: int = 5
    canny_low: int = 80
    canny_high: int = 160
    dilate_px: int = 2
    dilate_iterations: int = 1
    min_area_frac: float = 0.0008
    max_area_frac: float = 0.35
    max_aspect: float = 5.0
    min_side_px: int = 8
    max_side_px: int = 90
    retrieval: int = cv2.RETR_LIST
    duplicate_iou: float = 0.85

    def __post_init__(self) -> None:
        if self.blur_kernel_px < 1 or self.blur_kernel_px % 2 == 0:
            raise ValueError(f"blur_kernel_px {self.blur_kernel_px}: must be odd and >= 1")
        if not 0 <= self.canny_low <= self.canny_high:
            raise ValueError("canny thresholds: need 0 <= canny_low <= canny_high")
        if not 0 < self.min_area_frac < self.max_area_frac <= 1:
            raise ValueError("area fractions: need 0 < min_area_frac < max_area_frac <= 1")


def propose_boxes(rgb: NDArray[np.uint8], config: ProposalConfig | None = None) -> list[Box]:
    """Candidate object boxes in a frame, largest first.

    Args:
        rgb: (H, W, 3) uint8 RGB frame.
        config: Settings (defaults if None).

    Returns:
        Boxes that pass the size and shape filter.
    """
    config = config or ProposalConfig()
    h, w = rgb.shape[:2]
    k = config.blur_kernel_px
    blurred = cv2.GaussianBlur(np.ascontiguousarray(rgb), (k, k), 0)
    # Canny on each colour channel, joined: on the grey image alone an orange on a floor of
    # the same brightness has no edge at all.
    edges = np.zeros((h, w), np.uint8)
    for channel in cv2.split(blurred):
        edges = np.maximum(edges, cv2.Canny(channel, config.canny_low, config.canny_high))
    kernel = np.ones((config.dilate_px, config.dilate_px), np.uint8)
    dilated = cv2.dilate(edges, kernel, iterations=config.dilate_iterations)
    # Every contour, nested ones too: a fruit on a table or inside a floor tile's outline
    # is a contour within a contour, which external contours alone lose.
    contours, _ = cv2.findContours(dilated, config.retrieval, cv2.CHAIN_APPROX_SIMPLE)
    boxes: list[Box] = []
    for contour in contours:
        # A dilated outline has an outer and an inner contour: keep one box of the two.
        _add_if_new(boxes, Box(*(int(v) for v in cv2.boundingRect(contour))), (h, w), config)
    return sorted(boxes, key=lambda b: -b.area)


def _fits(box: Box, frame_hw: tuple[int, int], config: ProposalConfig) -> bool:
    """The size and shape filter."""
    share = box.area / float(frame_hw[0] * frame_hw[1])
    if not config.min_area_frac <= share <= config.max_area_frac:
        return False
    short, long = min(box.w, box.h), max(box.w, box.h)
    return long <= config.max_aspect * short and config.min_side_px <= short \
        and long <= config.max_side_px


def _add_if_new(boxes: list[Box], box: Box, frame_hw: tuple[int, int],
                config: ProposalConfig) -> None:
    """Append ``box`` if it passes the size and shape filter and duplicates none of ``boxes``."""
    if _fits(box, frame_hw, config) and all(box.iou(b) < config.duplicate_iou for b in boxes):
        boxes.append(box)


@dataclass(frozen=True)
class ColourFilterConfig:
    """Settings of the colour filter, in CIE LCh (Lab as lightness, chroma and hue angle).

    A chromatic colour matches pixels of nearly its hue angle whose chroma is within a
    band around its own: shade and light colour scale chroma and lightness but move the hue
    angle little. A nearly grey colour (white, black, dull brown) has no stable hue, so it
    matches by Lab distance with lightness weighed down instead.

    Attributes:
        hue_tolerance_deg: Largest hue-angle difference.
        chroma_band: (low, high) factors of the colour's chroma a pixel may have.
        grey_chroma: Below this chroma (OpenCV 8-bit Lab units) a colour counts as grey.
        grey_tolerance: Lab distance for grey colours.
        lightness_weight: Weight of the L difference in that distance.
        min_share: Smallest share of a dominant colour for it to count.
        min_ratio: Smallest share of matching pixels for a box to be kept.
        diagonal_span: A box under ``min_ratio`` is still kept if its matching pixels fill
            ``min_ratio`` of their own rotated rectangle and that rectangle's long side is at
            least this share of the box's diagonal: a thin fruit lying across its box (a
            banana lying at a slant fills only a small share of its box, though all of it
            carries its colour). 0 turns this off.
    """

    hue_tolerance_deg: float = 22.0
    chroma_band: tuple[float, float] = (0.65, 1.8)
    grey_chroma: float = 12.0
    grey_tolerance: float = 14.0
    lightness_weight: float = 0.35
    min_share: float = 0.15
    min_ratio: float = 0.35
    diagonal_span: float = 0.8

    def __post_init__(self) -> None:
        if self.hue_tolerance_deg <= 0 or self.grey_tolerance <= 0:
            raise ValueError("tolerances must be > 0")
        if not 0 <= self.chroma_band[0] < self.chroma_band[1]:
            raise ValueError("chroma_band: need 0 <= low < high")
        if not 0 <= self.min_ratio <= 1:
            raise ValueError("min_ratio must be in 0..1")


def _chroma_hue(lab: NDArray[np.float32]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    a, b = lab[..., 1] - 128.0, lab[..., 2] - 128.0
    return np.hypot(a, b), np.degrees(np.arctan2(b, a))


def colour_mask(rgb: NDArray[np.uint8], colours: Sequence[Colour],
                config: ColourFilterConfig | None = None) -> NDArray[np.bool_]:
    """(H, W) True where a pixel carries one of the colours.

    Colours under ``min_share`` are left out, except the most common one, which always
    counts.

    Raises:
        ValueError: If no colour is given.
    """
    config = config or ColourFilterConfig()
    if not colours:
        raise ValueError("no dominant colour to filter by")
    top = max(colours, key=lambda c: c.share)
    used = [c for c in colours if c.share >= config.min_share or c is top]
    lab = to_lab(rgb)
    chroma, hue = _chroma_hue(lab)
    mask = np.zeros(rgb.shape[:2], dtype=bool)
    for colour in used:
        ref = np.asarray(colour.lab, np.float32)
        c_ref, h_ref = _chroma_hue(ref)
        if c_ref < config.grey_chroma:
            d = lab - ref
            d2 = (config.lightness_weight * d[..., 0]) ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2
            mask |= d2 <= config.grey_tolerance**2
            continue
        dh = np.abs((hue - h_ref + 180.0) % 360.0 - 180.0)
        low, high = config.chroma_band
        mask |= (dh <= config.hue_tolerance_deg) & (chroma >= low * c_ref) & (
            chroma <= high * c_ref)
    return mask


@dataclass(frozen=True)
class ColourMatch:
    """A proposal that passed the colour filter.

    Attributes:
        box: The box.
        ratio: Share of its pixels that carry a dominant colour.
    """

    box: Box
    ratio: float


def filter_by_colour(rgb: NDArray[np.uint8], boxes: Sequence[Box], colours: Sequence[Colour],
                     config: ColourFilterConfig | None = None, *,
                     mask: NDArray[np.bool_] | None = None) -> list[ColourMatch]:
    """The boxes whose share of dominant-colour pixels reaches ``min_ratio``, best first.

    ``mask``: the frame's :func:`colour_mask` for these colours and settings, when the caller
    has it already (the colour blobs' proposals use it too).
    """
    config = config or ColourFilterConfig()
    if not boxes:
        return []
    if mask is None:
        mask = colour_mask(rgb, colours, config)
    counts = mask.astype(np.int32)
    # A summed-area table makes each box's count four look-ups.
    table = np.pad(counts.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    kept = []
    for b in boxes:
        count = (table[b.y + b.h, b.x + b.w] - table[b.y, b.x + b.w]
                 - table[b.y + b.h, b.x] + table[b.y, b.x])
        ratio = float(count) / b.area
        if ratio < config.min_ratio and config.diagonal_span > 0 and count >= 3:
            ratio = max(ratio, _diagonal_ratio(counts[b.y:b.y + b.h, b.x:b.x + b.w],
                                               config.diagonal_span))
        if ratio >= config.min_ratio:
            kept.append(ColourMatch(b, ratio))
    return sorted(kept, key=lambda m: -m.ratio)


def _diagonal_ratio(inside: NDArray[np.int32], span: float) -> float:
    """The share of matching pixels in their own rotated rectangle.

    0 unless that rectangle runs across the box: its long side ``span`` of the box's
    diagonal or more.
    """
    rows, cols = np.nonzero(inside)
    points = np.stack([cols, rows], axis=1).astype(np.float32)
    (_, _), (a, b), _ = cv2.minAreaRect(points)
    h, w = inside.shape
    # +1: pixel centres span one pixel less than the pixels themselves.
    long_side, short_side = max(a, b) + 1.0, min(a, b) + 1.0
    if long_side < span * float(np.hypot(w, h)):
        return 0.0
    return min(1.0, len(rows) / (long_side * short_side))


def colour_boxes(rgb: NDArray[np.uint8], colours: Sequence[Colour],
                 config: ProposalConfig | None = None,
                 colour: ColourFilterConfig | None = None, *,
                 mask: NDArray[np.bool_] | None = None) -> list[Box]:
    """Boxes round the blobs of pixels that carry the colours, largest first.

    A second source of proposals beside the edges: a fruit whose outline runs into another
    edge (a wall's foot or a wardrobe's corner behind it, cutting through its silhouette) is
    one contour with that edge, far larger than a fruit, and the size filter drops it; the
    fruit's own colour still makes a blob of its size. The mask (:func:`colour_mask`) is
    closed with a 3 x 3 square first, so that a mottled peel is one blob; the blobs' boxes
    pass the same size and shape filter as the edge proposals. ``mask``: the frame's
    :func:`colour_mask`, when the caller has it already.
    """
    config = config or ProposalConfig()
    if mask is None:
        mask = colour_mask(rgb, colours, colour)
    closed = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    count, _, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8)
    boxes: list[Box] = []
    for x, y, bw, bh, _ in stats[1:count]:  # 0 is the unmasked background
        _add_if_new(boxes, Box(int(x), int(y), int(bw), int(bh)), rgb.shape[:2], config)
    return sorted(boxes, key=lambda b: -b.area)


def coloured_proposals(rgb: NDArray[np.uint8], colours: Sequence[Colour],
                       config: ProposalConfig | None = None,
                       colour: ColourFilterConfig | None = None, *,
                       mask: NDArray[np.bool_] | None = None) -> list[Box]:
    """The edge proposals (:func:`propose_boxes`), then the colour blobs' boxes.

    The blobs' boxes (:func:`colour_boxes`, from ``mask`` if given) are added where they
    duplicate no edge box.
    """
    config = config or ProposalConfig()
    boxes = propose_boxes(rgb, config)
    for box in colour_boxes(rgb, colours, config, colour, mask=mask):
        _add_if_new(boxes, box, rgb.shape[:2], config)
    return boxes
