"""The laser's size check and the combined match score, on synthetic frames and scans."""

import math

import cv2
import numpy as np
import pytest

from perception.colours import histogram_agreement, lab_histogram, object_mask
from perception.geometry import Extent, SizePrior, box_extent, box_position, range_through
from perception.matcher import Imagined, MatchConfig, score_frame
from perception.proposals import Box
from perception.similarity import DeepSimilarity
from tests.synthetic import FRUIT_ON_WALL_FOOT, fruit_on_wall_foot

FX = 160 / math.tan(math.radians(40))
ANGLES = np.radians(np.arange(-90, 91, dtype=np.float64))


def _scan(default_m=5.0, near=()):
    """Ranges over +-90 deg; ``near`` holds (bearing_deg_low, bearing_deg_high, range_m)."""
    ranges = np.full(len(ANGLES), default_m, np.float32)
    for low, high, reach in near:
        ranges[(ANGLES >= math.radians(low)) & (ANGLES <= math.radians(high))] = reach
    return ranges


def test_a_box_is_placed_in_the_map_along_its_bearing():
    # Straight ahead of a robot at (1, 2) facing +y: 3 m further along y.
    assert box_position(Box(150, 100, 20, 30), FX, 160.0, 3.0, (1.0, 2.0, math.pi / 2)) \
        == pytest.approx((1.0, 5.0))
    # A box centred 20 degrees left of the centre column, robot facing +x at the origin.
    u = 160 - FX * math.tan(math.radians(20))
    x, y = box_position(Box(round(u) - 5, 100, 10, 10), FX, 160.0, 2.0, (0.0, 0.0, 0.0))
    assert math.degrees(math.atan2(y, x)) == pytest.approx(20, abs=0.5)
    assert math.hypot(x, y) == pytest.approx(2.0)


def test_a_box_is_measured_at_the_range_of_the_nearest_return_in_its_bearings():
    # A 20 px box around the centre column; an object 2 m away at the centre bearing.
    box = Box(150, 100, 20, 30)
    extent = box_extent(box, FX, FX, 160.0, ANGLES, _scan(5.0, [(-1, 1, 2.0)]))
    assert extent is not None and extent.range_m == pytest.approx(2.0)
    assert extent.width_m == pytest.approx(20 * 2.0 / FX, rel=0.01)
    assert extent.height_m == pytest.approx(30 * 2.0 / FX, rel=0.01)
    # The same box over a bare wall 5 m away is 2.5 times larger.
    far = box_extent(box, FX, FX, 160.0, ANGLES, _scan(5.0))
    assert far is not None and far.width_m == pytest.approx(extent.width_m * 2.5, rel=0.01)
    # A zoomed frame (twice the focal length) halves the size of the same pixels.
    zoomed = box_extent(box, 2 * FX, 2 * FX, 160.0, ANGLES, _scan(5.0))
    assert zoomed is not None and zoomed.width_m == pytest.approx(far.width_m / 2, rel=0.05)
    # Left of centre is a positive bearing: an object at +20 deg is in a box left of centre.
    u = 160 - FX * math.tan(math.radians(20))
    left = box_extent(Box(round(u) - 5, 100, 10, 10), FX, FX, 160.0, ANGLES,
                      _scan(5.0, [(19, 21, 1.0)]))
    assert left is not None and left.range_m == pytest.approx(1.0)


def test_no_beam_in_the_bearings_gives_no_extent():
    narrow = np.radians(np.arange(-10, 11, dtype=np.float64))
    assert box_extent(Box(0, 0, 10, 10), FX, FX, 160.0, narrow,
                      np.full(len(narrow), 2.0, np.float32)) is None


def test_the_range_through_a_box_is_its_middle_beams_not_a_grazing_one():
    # A 40 px box about the centre column spans about +-6 degrees: the fruit 1.2 m away
    # fills its middle; an obstacle's corner 0.3 m away grazes its right side.
    box = Box(140, 100, 40, 40)
    scan = _scan(5.0, [(-3, 3, 1.2), (-7, -5, 0.3)])
    assert box_extent(box, FX, FX, 160.0, ANGLES, scan).range_m == pytest.approx(0.3)
    assert range_through(box, FX, 160.0, ANGLES, scan) == pytest.approx(1.2)
    # A box narrower than a beam's spacing takes the beam nearest its centre.
    u = 160 - FX * math.tan(math.radians(10.4))
    thin = Box(round(u) - 1, 100, 2, 10)
    assert range_through(thin, FX, 160.0, ANGLES, _scan(5.0, [(10, 10, 2.0)])) \
        == pytest.approx(2.0)
    narrow = np.radians(np.arange(-10, 11, dtype=np.float64))
    assert range_through(Box(0, 0, 10, 10), FX, 160.0, narrow,
                         np.full(len(narrow), 2.0, np.float32)) is None


def test_the_size_prior():
    prior = SizePrior()
    assert prior.admits(None)
    assert prior.admits(Extent(1.0, 0.08, 0.08))
    assert not prior.admits(Extent(6.8, 2.3, 1.5))    # floor seen through a doorway
    assert not prior.admits(Extent(1.0, 0.01, 0.01))  # a speck
    assert not prior.admits(Extent(9.0, 0.1, 0.1))    # beyond the room
    with pytest.raises(ValueError, match="min_m < max_m"):
        SizePrior(min_m=0.5, max_m=0.2)


def _disc(rgb, background=(200, 200, 205), radius=20, size=64):
    img = np.full((size, size, 3), background, np.uint8)
    cv2.circle(img, (size // 2, size // 2), radius, rgb, -1)
    return img


def test_colour_histograms_agree_for_the_same_colour_on_any_background():
    orange_a = _disc((235, 130, 20))
    orange_b = _disc((230, 125, 25), background=(90, 70, 50), radius=15)
    red = _disc((200, 30, 30))
    h = [lab_histogram(im, object_mask(im)[0]) for im in (orange_a, orange_b, red)]
    assert histogram_agreement(h[0], h[0]) == pytest.approx(1.0, abs=1e-3)
    assert histogram_agreement(h[0], h[1]) > 0.7 > 0.2 > histogram_agreement(h[0], h[2])
    mask = object_mask(orange_b)[0]
    assert mask[32, 32] and not mask[0, 0]


@pytest.fixture(scope="module")
def similarity():
    return DeepSimilarity()


def _frame(colour, x=160, radius=14):
    frame = np.full((240, 320, 3), (150, 145, 140), np.uint8)
    cv2.circle(frame, (x, 150), radius, colour, -1)
    return frame


def test_the_described_colour_outscores_a_fruit_of_a_near_colour(similarity):
    # An orange and a red apple: both pass a loose colour filter, the score tells them apart.
    reference = Imagined.from_images([_disc((235, 130, 20)), _disc((225, 120, 30), radius=17)],
                                     similarity)
    config = MatchConfig(threshold=0.0)
    orange = score_frame(_frame((232, 128, 24)), reference, config)
    red = score_frame(_frame((215, 70, 35)), reference, config)
    assert orange and orange[0].box.iou(Box(146, 136, 29, 29)) > 0.5
    assert orange[0].score > 0.6
    assert not red or red[0].score < orange[0].score - 0.2
    best = orange[0]
    assert best.score == pytest.approx(math.sqrt(best.similarity * best.colour_agreement))


def test_a_fruit_the_edges_miss_is_scored_from_its_colour_blob(similarity):
    reference = Imagined.from_images([_disc((165, 118, 50))], similarity)
    frame, truth = fruit_on_wall_foot(), Box(*FRUIT_ON_WALL_FOOT)
    config = MatchConfig(threshold=0.0)
    scored = score_frame(frame, reference, config)
    assert scored and scored[0].box.iou(truth) >= 0.7
    edges_only = score_frame(frame, reference, MatchConfig(threshold=0.0, colour_proposals=False))
    assert all(c.box.iou(truth) < 0.5 for c in edges_only)


def test_a_box_the_laser_shows_too_large_is_not_scored(similarity):
    reference = Imagined.from_images([_disc((235, 130, 20))], similarity)
    frame = _frame((232, 128, 24), radius=30)  # 60 px across
    ranges = _scan(5.0)  # nothing near: the disc would be 1.6 m wide at the wall
    near = _scan(5.0, [(-12, 12, 0.6)])  # something 0.6 m ahead: 19 cm across

    def extents(scan):
        return lambda box: box_extent(box, FX, FX, 160.0, ANGLES, scan)

    assert score_frame(frame, reference, extent_of=extents(ranges)) == []
    kept = score_frame(frame, reference, extent_of=extents(near))
    assert kept and kept[0].extent is not None and kept[0].extent.range_m == pytest.approx(0.6)
    with pytest.raises(ValueError, match="no imagined image"):
        Imagined.from_images([], similarity)


def test_the_closed_set_reference_scores_crops_of_any_size_by_the_kind_s_classes():
    import torch

    from perception.closed_set import ClosedSet
    from perception.fruit_classifier import FruitClassifier, SmallCNN

    torch.manual_seed(0)
    classifier = FruitClassifier(SmallCNN(3).eval(), ["fresh orange", "rotten orange",
                                                      "green apple"], {})
    reference = ClosedSet(classifier, "orange")
    assert reference.colours is None and reference.columns() == [0, 1]
    crops = [np.full((30, 44, 3), 200, np.uint8), np.zeros((64, 64, 3), np.uint8),
             np.full((90, 70, 3), 90, np.uint8)]
    scores = reference.score(crops)
    p = classifier.probabilities(crops)
    assert [s.score for s in scores] == pytest.approx(list(p[:, 0] + p[:, 1]))
    with pytest.raises(ValueError, match="knows no 'banana'; it knows apple, orange"):
        ClosedSet(classifier, "banana")
