"""The Table 2 scores on distributions whose answers are known."""

import numpy as np
import pytest

from perception.gan_scores import class_accuracy, frechet_distance, inception_style_score
from sim_world.dataset import captions_by_class, captions_for, heldout_caption_set


def test_the_inception_style_score_counts_confident_distinct_classes():
    confident = np.eye(4)[np.repeat(np.arange(4), 50)] * 0.999 + 0.001 / 4
    score, spread = inception_style_score(confident)
    assert score == pytest.approx(4.0, rel=0.05) and spread < 0.2  # grouped rows shuffled
    same = np.tile([[0.7, 0.1, 0.1, 0.1]], (200, 1))
    assert inception_style_score(same)[0] == pytest.approx(1.0, abs=1e-6)
    unsure = np.full((200, 4), 0.25)
    assert inception_style_score(unsure)[0] == pytest.approx(1.0, abs=1e-6)


def test_the_frechet_distance():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(2000, 3))
    assert frechet_distance(a, a) == pytest.approx(0.0, abs=1e-6)
    shifted = a + np.array([3.0, 0.0, 4.0])
    assert frechet_distance(a, shifted) == pytest.approx(25.0, rel=1e-3)
    wider = a * 2.0  # covariance 4 I against I: 3 * (1 + 4 - 2 * 2) = 3
    assert frechet_distance(a, wider) == pytest.approx(3.0, rel=0.1)


def test_the_scoring_captions_cover_every_class_in_held_out_phrasings():
    captions = heldout_caption_set()
    assert len(captions) == 8 * 3 * 3 and len(set(captions)) > 8 * 3
    assert any("greenish" not in c and "orange" in c for c in captions)


def test_class_accuracy_counts_classes_and_kinds_per_picture():
    class Imaginer:  # pictures that carry their caption, as the generator drew them
        def imagine(self, text, n, rng):
            return [text] * n

    class Classifier:  # right for apples; a banana always taken for a rotten banana
        def predict(self, images):
            return ["rotten banana" if "banana" in t else t for t in images]

    captions = {"fresh apple": ["fresh apple"], "fresh banana": ["fresh banana"] * 3}
    got = class_accuracy(Imaginer(), Classifier(), captions, per_caption=2)
    assert got["per_class"] == {"fresh apple": 1.0, "fresh banana": 0.0}
    assert got["accuracy"] == pytest.approx(2 / 8) and got["kind_accuracy"] == 1.0


def test_the_validation_captions_are_training_phrasings_of_other_draws():
    validation = captions_by_class(captions_for, draws=2, seed=11)
    assert len(validation) == 8 and all(len(c) == 2 * 8 for c in validation.values())
    test = set(heldout_caption_set())
    assert not test & {c for cs in validation.values() for c in cs}
    assert captions_by_class(captions_for, draws=2, seed=11) == validation  # seeded
