"""Dominant colours of an object in a picture (the colour half of the paper's Algorithm 3).

Pixels are clustered with k-means in CIE Lab (perceptually even, so distances mean what
they look like); clusters that cover much of the picture's border, or that are not gathered
in its centre, are taken as background and left out; the remaining clusters, by share of
the object's pixels, are its dominant colours. Reference: the paper's Algorithm 3; Lloyd's
k-means with k-means++ seeding (Arthur and Vassilvitskii 2007).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Colour:
    """One dominant colour.

    Attributes:
        rgb: Mean RGB of the cluster, 0..255.
        lab: Mean CIE Lab (OpenCV 8-bit scaling: L 0..255, a and b offset by 128).
        share: Share of the object's pixels in this cluster.
    """

    rgb: tuple[float, float, float]
    lab: tuple[float, float, float]
    share: float

    @property
    def hue_deg(self) -> float:
        """HSV hue in degrees."""
        r, g, b = (c / 255.0 for c in self.rgb)
        return colorsys.rgb_to_hsv(r, g, b)[0] * 360.0

    @property
    def saturation(self) -> float:
        """HSV saturation in 0..1."""
        r, g, b = (c / 255.0 for c in self.rgb)
        return colorsys.rgb_to_hsv(r, g, b)[1]


def to_lab(image: NDArray[np.uint8]) -> NDArray[np.float32]:
    """(H, W, 3) RGB uint8 to Lab float32 (OpenCV 8-bit scaling)."""
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2LAB).astype(np.float32)


def kmeans(points: NDArray[np.float32], k: int, rng: np.random.Generator, iterations: int = 20
           ) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Lloyd's k-means with k-means++ seeding; returns (centres (k, D), labels (N,))."""
    n = len(points)
    k = max(1, min(k, n))
    centres = [points[int(rng.integers(n))]]
    d2 = ((points - centres[0]) ** 2).sum(1)
    for _ in range(1, k):
        total = d2.sum()
        if total <= 0:
            break
        nxt = points[int(rng.choice(n, p=d2 / total))]
        centres.append(nxt)
        d2 = np.minimum(d2, ((points - nxt) ** 2).sum(1))
    c = np.stack(centres)
    labels = np.zeros(n, dtype=np.int64)
    columns = [points[:, i:i + 1] for i in range(points.shape[1])]
    for step in range(iterations):
        # Squared distances summed one coordinate at a time, in the order a sum over the
        # last axis takes (the same floats), without an (N, k, D) array.
        dist = (columns[0] - c[:, 0]) ** 2
        for i in range(1, len(columns)):
            dist += (columns[i] - c[:, i]) ** 2
        new = dist.argmin(1)
        if np.array_equal(new, labels) and step > 0:
            break
        labels = new
        for j in range(len(c)):
            members = points[labels == j]
            if len(members):
                c[j] = members.mean(0)
    return c.astype(np.float32), labels


def object_mask(image: NDArray[np.uint8], k: int = 4, rng: np.random.Generator | None = None,
                background_share: float = 0.35, central_share: float = 0.45
                ) -> tuple[NDArray[np.bool_], NDArray[np.float32], NDArray[np.int64]]:
    """Which pixels are the object's, by k-means in Lab with background clusters left out.

    Args:
        image: (H, W, 3) uint8 RGB, the object roughly centred.
        k: Clusters over the whole picture (background included).
        rng: Seeding randomness (default: a fixed seed, so results repeat).
        background_share: A cluster holding more than this share of the border pixels is
            background.
        central_share: A cluster with less than this share of its pixels in the central
            quarter of the picture is background too.

    Returns:
        (mask (H, W), Lab pixels (H*W, 3), cluster labels (H*W,)). If every cluster looked
        like background, the mask is the central quarter.
    """
    rng = rng or np.random.default_rng(0)
    lab = to_lab(image)
    h, w, _ = lab.shape
    pts = lab.reshape(-1, 3)
    centres, labels = kmeans(pts, k, rng)
    grid_labels = labels.reshape(h, w)
    border = np.concatenate([grid_labels[0], grid_labels[-1], grid_labels[:, 0],
                             grid_labels[:, -1]])
    border_share = np.bincount(border, minlength=len(centres)) / len(border)
    # A cluster is the object's when it is rare on the border and gathered in the centre:
    # a background split over several clusters by shading has each part under the border
    # threshold, but spread over the whole picture (about a quarter of it in the centre).
    centre = np.zeros((h, w), dtype=bool)
    centre[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4] = True
    counts = np.bincount(labels, minlength=len(centres))
    central = np.bincount(grid_labels[centre], minlength=len(centres)) / np.maximum(1, counts)
    keep = np.flatnonzero((border_share <= background_share) & (central >= central_share))
    mask = np.isin(grid_labels, keep)
    if not mask.any():
        mask = centre
    return mask, pts, labels


def dominant_colours(image: NDArray[np.uint8], k: int = 4, rng: np.random.Generator | None = None,
                     background_share: float = 0.35, central_share: float = 0.45
                     ) -> list[Colour]:
    """The object's dominant colours, most common first, background clusters left out.

    The arguments are :func:`object_mask`'s.

    Returns:
        The object's colours with their shares (summing to 1).
    """
    grid_mask, pts, labels = object_mask(image, k, rng, background_share, central_share)
    mask = grid_mask.reshape(-1)
    keep = np.unique(labels[mask])
    rgb = image.reshape(-1, 3).astype(np.float64)
    total = mask.sum()
    out = []
    for j in keep:
        members = mask & (labels == j)
        count = int(members.sum())
        if count == 0:
            continue
        m_rgb = rgb[members].mean(0)
        m_lab = pts[members].mean(0)
        out.append(Colour((float(m_rgb[0]), float(m_rgb[1]), float(m_rgb[2])),
                          (float(m_lab[0]), float(m_lab[1]), float(m_lab[2])), count / total))
    return sorted(out, key=lambda c: -c.share)


HISTOGRAM_BINS = (4, 24, 24)
"""Lab histogram bins (L, a, b). Colour carries the variant (a greenish orange, a rotten
banana), lightness mostly shading, so a and b are binned finely and L coarsely (measured:
``auc_colour`` of benchmarks/perception.py)."""


def lab_histogram(image: NDArray[np.uint8], mask: NDArray[np.bool_],
                  bins: tuple[int, int, int] = HISTOGRAM_BINS) -> NDArray[np.float32]:
    """Normalised Lab histogram of the masked pixels (uniform if the mask is empty)."""
    lab = to_lab(image)[mask]
    hist, _ = np.histogramdd(lab, bins=bins, range=[(0.0, 256.0)] * 3)
    hist = hist.astype(np.float32) + 1e-6
    return (hist / hist.sum()).astype(np.float32)


def histogram_agreement(p: NDArray[np.float32], q: NDArray[np.float32]) -> float:
    """Bhattacharyya coefficient of two normalised histograms: 1 alike, 0 disjoint."""
    return float(np.sqrt(p * q).sum())


HUE_BANDS: tuple[tuple[float, str], ...] = (
    (15, "red"), (40, "orange"), (70, "yellow"), (160, "green"), (260, "blue"), (330, "purple"),
    (360, "red"))
"""Coarse colour words by hue: each band's word holds below its upper limit (degrees)."""
GREY_BELOW = 0.2
"""Below this saturation or value a colour is grey, whatever its hue."""


def hue_name(hue_deg: float, saturation: float, value: float = 1.0) -> str:
    """A coarse colour word for a hue (for reports and checks)."""
    if saturation < GREY_BELOW or value < GREY_BELOW:
        return "grey"
    for limit, name in HUE_BANDS:
        if hue_deg < limit:
            return name
    return "red"


def hue_centre(name: str) -> float:
    """The middle of a :data:`HUE_BANDS` word's band, in degrees ("red" wraps round 0: 352.5)."""
    lower, spans = 0.0, []
    for limit, word in HUE_BANDS:
        if word == name:
            spans.append((lower, limit))
        lower = limit
    if not spans:
        raise ValueError(f"unknown hue name {name!r}; allowed: "
                         f"{', '.join(dict.fromkeys(w for _, w in HUE_BANDS))}")
    if len(spans) == 2:  # the band that wraps: [0, 15) and [330, 360) are [330, 375)
        (_, upper), (lower, _) = sorted(spans)
        return ((lower + upper + 360.0) / 2.0) % 360.0
    (lower, upper), = spans
    return (lower + upper) / 2.0


def recoloured(image: NDArray[np.uint8], mask: NDArray[np.bool_], hue_deg: float
               ) -> NDArray[np.uint8]:
    """``image`` with the masked pixels' hue set to ``hue_deg`` (degrees).

    Their HSV saturation and value, the shading and texture, are kept; the other pixels are
    untouched.
    """
    hsv = cv2.cvtColor(np.ascontiguousarray(image, dtype=np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    hsv[..., 0][mask] = hue_deg % 360.0
    rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    out = image.copy()
    out[mask] = np.clip(np.round(rgb[mask] * 255.0), 0, 255).astype(np.uint8)
    return out


WORD_HUES: dict[str, str] = {
    "red": "red", "crimson": "red", "maroon": "red", "reddish": "red",
    "green": "green", "lime": "green", "greenish": "green",
    "yellow": "yellow", "golden": "yellow", "yellowish": "yellow", "sunny": "yellow",
}
"""The :func:`hue_name` a colour word of a description says. Words that say no single hue
are left out: tones ("bright", "dark"), and "brown" and "black", which are dark shades of
several hues rather than one."""


def hue_names(image: NDArray[np.uint8]) -> NDArray[np.str_]:
    """:func:`hue_name` of every pixel of an (H, W, 3) uint8 RGB image, as an (H, W) array."""
    hsv = cv2.cvtColor(np.ascontiguousarray(image, dtype=np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]  # degrees, 0..1, 0..1
    limits = np.array([limit for limit, _ in HUE_BANDS], dtype=np.float32)
    words = np.array([name for _, name in HUE_BANDS] + ["red"])  # at 360 and above: red
    names = words[np.searchsorted(limits, hue, side="right")]
    names[(sat < GREY_BELOW) | (val < GREY_BELOW)] = "grey"
    return names


def named_share(image: NDArray[np.uint8], names: frozenset[str],
                mask: NDArray[np.bool_] | None = None) -> float:
    """Share of the object's pixels whose hue is one of ``names``.

    ``mask``: the object's pixels, if the caller has them (default: :func:`object_mask`).
    """
    if mask is None:
        mask = object_mask(image)[0]
    return float(np.isin(hue_names(image)[mask], list(names)).mean())


IMAGINED_BANDS: dict[str, tuple[tuple[float, float], ...]] = {
    "red": ((0.0, 15.0), (340.0, 360.0)), "orange": ((15.0, 40.0),),
    "yellow": ((40.0, 70.0),), "green": ((70.0, 170.0),)}
"""Hue bands (degrees, lower bound included) of the imagined-colour check (DESIGN.md,
"Imagined colour")."""


def imagined_colour_share(image: NDArray[np.uint8], hue: str) -> float:
    """Share of an imagined picture's coloured pixels in the band of ``hue``.

    DESIGN.md's "Imagined colour": the central half of the tile, pixels with HSV saturation
    above 0.3 and value above 0.2; 0.0 when none is that coloured.
    """
    if hue not in IMAGINED_BANDS:
        raise ValueError(f"unknown hue {hue!r}; allowed: {', '.join(IMAGINED_BANDS)}")
    h, w = image.shape[:2]
    centre = np.ascontiguousarray(image[h // 4: h - h // 4, w // 4: w - w // 4],
                                  dtype=np.float32) / 255.0
    hsv = cv2.cvtColor(centre, cv2.COLOR_RGB2HSV)
    coloured = (hsv[..., 1] > 0.3) & (hsv[..., 2] > 0.2)
    if not coloured.any():
        return 0.0
    hues = hsv[..., 0][coloured]
    inside = np.zeros(hues.shape, dtype=bool)
    for lower, upper in IMAGINED_BANDS[hue]:
        inside |= (hues >= lower) & (hues < upper)
    return float(inside.mean())
