"""Box proposals and the colour filter (Algorithm 3) on synthetic frames."""

import cv2
import numpy as np
import pytest

from perception.colours import dominant_colours, kmeans
from perception.proposals import (
    Box,
    ColourFilterConfig,
    ProposalConfig,
    colour_boxes,
    colour_mask,
    coloured_proposals,
    filter_by_colour,
    propose_boxes,
)
from tests.synthetic import FRUIT_ON_WALL_FOOT, fruit_on_wall_foot


def _frame(rng):
    """A 320x240 floor with texture, an orange disc and a green disc."""
    frame = np.full((240, 320, 3), (150, 140, 130), np.uint8)
    frame = np.clip(frame + rng.normal(0, 4, frame.shape), 0, 255).astype(np.uint8)
    cv2.line(frame, (0, 200), (319, 190), (110, 105, 100), 2)  # a floor seam
    cv2.circle(frame, (80, 120), 22, (235, 130, 20), -1)
    cv2.circle(frame, (230, 110), 20, (60, 170, 40), -1)
    return frame


def _imagined(rgb):
    img = np.full((64, 64, 3), (200, 200, 205), np.uint8)
    cv2.circle(img, (32, 32), 20, rgb, -1)
    return img


ORANGE_BOX, GREEN_BOX = Box(58, 98, 45, 45), Box(210, 90, 41, 41)


def test_each_disc_gets_a_tight_proposal():
    boxes = propose_boxes(_frame(np.random.default_rng(0)))
    assert max(b.iou(ORANGE_BOX) for b in boxes) >= 0.7
    assert max(b.iou(GREEN_BOX) for b in boxes) >= 0.7
    # The seam runs across the frame: too long and thin to be an object.
    assert all(b.w < 300 for b in boxes)


def test_the_colour_filter_keeps_the_imagined_colour_only():
    frame = _frame(np.random.default_rng(1))
    boxes = propose_boxes(frame)
    colours = dominant_colours(_imagined((240, 135, 25)))
    kept = filter_by_colour(frame, boxes, colours)
    assert kept and kept[0].box.iou(ORANGE_BOX) >= 0.7 and kept[0].ratio > 0.5
    assert all(m.box.iou(GREEN_BOX) < 0.3 for m in kept)
    green = filter_by_colour(frame, boxes, dominant_colours(_imagined((60, 175, 45))))
    assert green and green[0].box.iou(GREEN_BOX) >= 0.7


def test_a_thin_fruit_lying_across_its_box_is_kept_and_a_fragment_in_a_corner_is_not():
    frame = np.full((100, 120, 3), (150, 140, 130), np.uint8)
    cv2.line(frame, (12, 60), (100, 14), (235, 200, 30), 5)  # a banana at 28 degrees
    cv2.circle(frame, (20, 85), 4, (235, 200, 30), -1)       # a yellow speck below it
    colours = dominant_colours(_imagined((235, 200, 30)))
    across, corner = Box(10, 12, 93, 51), Box(10, 66, 50, 32)
    plain = filter_by_colour(frame, [across, corner], colours,
                             ColourFilterConfig(diagonal_span=0))
    assert plain == []  # by the box's share alone neither passes
    kept = filter_by_colour(frame, [across, corner], colours)
    assert [m.box for m in kept] == [across] and kept[0].ratio >= 0.35


def test_lightness_counts_less_than_hue():
    frame = np.zeros((10, 20, 3), np.uint8)
    frame[:, :10] = (240, 135, 25)   # lit orange
    frame[:, 10:] = (150, 84, 15)    # the same orange in shade
    colours = dominant_colours(_imagined((240, 135, 25)))
    mask = colour_mask(frame, colours)
    assert mask[:, :10].all() and mask[:, 10:].mean() > 0.9
    blue = np.full((4, 4, 3), (30, 60, 200), np.uint8)
    assert not colour_mask(blue, colours).any()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="odd"):
        ProposalConfig(blur_kernel_px=4)
    with pytest.raises(ValueError, match="area fractions"):
        ProposalConfig(min_area_frac=0.5, max_area_frac=0.1)
    with pytest.raises(ValueError, match="no dominant colour to filter by"):
        colour_mask(np.zeros((4, 4, 3), np.uint8), [], ColourFilterConfig())


def test_box_geometry():
    a, b = Box(0, 0, 10, 10), Box(5, 0, 10, 10)
    assert a.iou(b) == pytest.approx(50 / 150)
    assert a.iou(a) == 1.0 and a.iou(Box(20, 20, 2, 2)) == 0.0
    assert a.centre == (5.0, 5.0)
    assert a.crop(np.zeros((30, 30, 3), np.uint8)).shape == (10, 10, 3)


def test_a_fruit_whose_outline_runs_into_a_wall_s_foot_is_proposed_by_its_colour():
    frame, truth = fruit_on_wall_foot(), Box(*FRUIT_ON_WALL_FOOT)
    colours = dominant_colours(_imagined((165, 118, 50)))
    # The edges miss it: its outline runs into the wall's foot.
    assert max((b.iou(truth) for b in propose_boxes(frame)), default=0.0) < 0.5
    blobs = colour_boxes(frame, colours)
    assert len(blobs) == 1 and blobs[0].iou(truth) >= 0.7
    both = coloured_proposals(frame, colours)
    assert blobs[0] in both and set(propose_boxes(frame)) <= set(both)
    kept = filter_by_colour(frame, both, colours)
    assert kept and kept[0].box == blobs[0]
    # The frame's colour mask, computed once, gives the same blobs and the same filter.
    mask = colour_mask(frame, colours)
    assert colour_boxes(frame, colours, mask=mask) == blobs
    assert filter_by_colour(frame, both, colours, mask=mask) == kept


def test_colour_blobs_pass_the_size_filter_and_do_not_duplicate_edge_boxes():
    frame = _frame(np.random.default_rng(2))
    frame[10:14, 10:14] = (235, 130, 20)  # a 4 px fleck of the colour: too small a box
    colours = dominant_colours(_imagined((240, 135, 25)))
    blobs = colour_boxes(frame, colours)
    assert [b.iou(ORANGE_BOX) >= 0.7 for b in blobs] == [True]  # the disc, not the fleck
    # The edge proposals already hold the disc: nothing is added twice.
    assert len(coloured_proposals(frame, colours)) == len(propose_boxes(frame))


def test_k_means_finds_separate_clusters_and_labels_each_point_with_its_nearest_centre():
    rng = np.random.default_rng(3)
    truth = np.array([[40.0, 120.0, 130.0], [200.0, 128.0, 128.0], [120.0, 170.0, 90.0]])
    points = np.concatenate([c + rng.normal(0, 3, (300, 3)) for c in truth]).astype(np.float32)
    centres, labels = kmeans(points, 3, np.random.default_rng(0))
    found = sorted(map(tuple, np.round(centres, -1)))
    assert found == sorted(map(tuple, np.round(truth, -1)))
    nearest = ((points[:, None, :] - centres[None, :, :]) ** 2).sum(-1).argmin(1)
    assert np.array_equal(labels, nearest) and len(np.unique(labels)) == 3
