"""Deep image similarity (Algorithm 4) and the CSRT tracker, on synthetic pictures."""

import cv2
import numpy as np
import pytest

from perception.errors import CheckpointError
from perception.proposals import Box
from perception.similarity import NEUTRAL_RGB, DeepSimilarity, framed_on_neutral
from perception.tracker import Tracker


@pytest.fixture(scope="module")
def similarity():
    return DeepSimilarity()


def _disc(rgb, background=(200, 200, 205), radius=20, centre=(32, 32), size=64):
    img = np.full((size, size, 3), background, np.uint8)
    cv2.circle(img, centre, radius, rgb, -1)
    return img


def _square(rgb):
    img = np.full((64, 64, 3), (200, 200, 205), np.uint8)
    cv2.rectangle(img, (14, 14), (50, 50), rgb, -1)
    return img


def test_features_are_unit_length(similarity):
    feats = similarity.features([_disc((230, 120, 20)), _square((40, 160, 40))])
    assert feats.shape == (2, 1280)
    np.testing.assert_allclose(np.linalg.norm(feats, axis=1), 1.0, rtol=1e-5)


def test_a_similar_picture_scores_higher_than_a_different_one(similarity):
    imagined = [_disc((230, 120, 20)), _disc((220, 110, 30), radius=18)]
    crops = [_disc((235, 125, 25), radius=22, centre=(30, 34)), _square((40, 60, 200)),
             _disc((230, 120, 20))]
    scores = similarity.similarity(imagined, crops)
    assert scores.shape == (3,)
    assert scores[0] > scores[1] and scores[2] > scores[1]
    reference = similarity.features(imagined)
    np.testing.assert_allclose(similarity.similarity_to_features(reference, crops), scores,
                               atol=1e-5)


def test_similarity_edge_cases(similarity, tmp_path):
    assert similarity.similarity([_disc((1, 2, 3))], []).shape == (0,)
    with pytest.raises(ValueError, match="at least one imagined image"):
        similarity.similarity([], [_disc((1, 2, 3))])
    bad = tmp_path / "weights.pth"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot read EfficientNet weights"):
        DeepSimilarity(bad)
    with pytest.raises(CheckpointError, match="no EfficientNet-Lite0 weights"):
        DeepSimilarity(tmp_path / "missing.pth")


def _scene(x):
    frame = np.full((240, 320, 3), (150, 140, 130), np.uint8)
    cv2.rectangle(frame, (0, 180), (319, 239), (120, 110, 100), -1)
    cv2.circle(frame, (x, 120), 18, (235, 130, 20), -1)
    cv2.circle(frame, (x - 6, 114), 5, (250, 180, 90), -1)  # a highlight to lock onto
    return frame


def test_an_object_is_framed_in_a_square_at_its_own_aspect_on_neutral_ground():
    image = np.full((64, 64, 3), (10, 200, 30), np.uint8)
    mask = np.zeros((64, 64), bool)
    mask[40:50, 5:35] = True  # a 30 x 10 banana-like bar, off centre
    image[mask] = (230, 200, 40)
    out = framed_on_neutral(image, mask, margin=0.15)
    assert out.shape == (39, 39, 3)  # 30 px and 15 % of it on each side
    fruit = np.all(out == (230, 200, 40), axis=2)
    ys, xs = np.nonzero(fruit)
    assert fruit.sum() == 300 and (xs.max() - xs.min() + 1, ys.max() - ys.min() + 1) == (30, 10)
    assert abs((xs.min() + xs.max()) / 2 - 19) <= 1 and abs((ys.min() + ys.max()) / 2 - 19) <= 1
    assert np.all(out[~fruit] == NEUTRAL_RGB)
    empty = framed_on_neutral(image, np.zeros((64, 64), bool))
    assert empty.shape == image.shape and np.all(empty == NEUTRAL_RGB)


def test_the_tracker_follows_a_moving_fruit_and_reports_it_lost():
    tracker = Tracker()
    tracker.start(_scene(100), Box(82, 102, 37, 37))
    for x in range(104, 200, 4):
        box = tracker.update(_scene(x))
        assert box is not None
        assert abs(box.centre[0] - x) < 6 and abs(box.centre[1] - 120) < 6
    # The fruit jumps out of view: the track is lost, and stays lost until restarted.
    empty = np.full((240, 320, 3), (150, 140, 130), np.uint8)
    assert [tracker.update(empty) for _ in range(3)] == [None, None, None]
    assert tracker.box is None


def test_the_tracker_refuses_bad_use():
    tracker = Tracker()
    with pytest.raises(RuntimeError, match=r"before Tracker\.start"):
        tracker.update(_scene(100))
    with pytest.raises(ValueError, match="leaves the 320x240 frame"):
        tracker.start(_scene(100), Box(300, 100, 40, 40))


def test_the_tracker_starts_on_a_box_a_few_pixels_high():
    # A far banana's box from a magnified frame, carried to zoom 1: 16 x 4 pixels.
    frame = np.full((240, 320, 3), (150, 140, 130), np.uint8)
    cv2.rectangle(frame, (152, 75), (167, 78), (230, 200, 40), -1)
    tracker = Tracker()
    tracker.start(frame, Box(152, 75, 16, 4))
    box = tracker.update(frame)
    assert box is not None and box.iou(Box(152, 73, 16, 8)) > 0.3
    # At the frame's edge the widened box stays inside it.
    tracker.start(frame, Box(0, 0, 4, 2))
