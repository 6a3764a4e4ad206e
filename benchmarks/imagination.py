"""Imagination figures on this machine: speed and quality of the shipped generator.

Prints, as one JSON object on its last line:
- ``imagine_1_ms``, ``imagine_8_ms``: median time of ``Imaginer.imagine`` for 1 and 8
  pictures (text embedding cached, as in a mission that imagines one description).
- ``classifier_real_accuracy``: the fruit classifier on real renders: its held-out split of
  ``--data``, or, by default, a small set rendered here with a seed training never used.
- ``imagined_class_accuracy``: share of imagined pictures that the classifier puts in the
  caption's class, over captions phrased as training never phrases them (8 classes x
  3 attribute draws x 3 phrasings x 8 pictures); ``imagined_kind_accuracy`` counts only
  apple / banana / orange.
- ``hues``: median dominant hue (degrees) and its colour word for the colour checks and the
  held-out combinations ("an orange with a greenish tinge", "a reddish banana", ...).
- ``heldout_hue_share``: the median, over the three held-out pairs (greenish orange, reddish
  banana, yellow apple; sim_world.dataset.HELD_OUT), of the median share per picture of its
  coloured pixels in the pair's hue band (DESIGN.md, "Imagined colour"), over 16 phrasings x
  32 draws each, as the generator draws them (no pool, no critic); ``heldout_pairs`` per
  pair; ``heldout_kind_accuracy``: the share of those draws the fruit classifier gives the
  pair's kind; ``heldout_kind_accuracy_grey``: the same by the kind classifier (grey
  pictures, blind to colour); ``heldout_shape_kind_accuracy``: the fruit classifier's kind
  on the pictures the factorised generator's shape stage drew them on (the draws
  themselves for another generator); ``heldout_real``: real renders of the pairs, each
  classifier's kind accuracy on them (what it can be trusted with) and each pair's hue
  share (the world's own greenish orange is yellow-orange, not green).
- ``train_minutes``: from the checkpoint's sidecar.

    .venv/bin/python benchmarks/imagination.py [--data runs/dataset] [--checkpoint FILE]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.services import shipped_classifier, shipped_kind_classifier  # noqa: E402
from perception.colours import dominant_colours, hue_name, imagined_colour_share  # noqa: E402
from perception.fruit_classifier import FruitClassifier, kind_of, split  # noqa: E402
from perception.gan_scores import class_accuracy  # noqa: E402
from perception.gan_training import load_captioned_images  # noqa: E402
from perception.imagination import Imaginer  # noqa: E402
from sim_world.dataset import (  # noqa: E402
    HELD_OUT_HUES,
    DatasetConfig,
    captions_by_class,
    heldout_captions,
    heldout_pair_captions,
    render_dataset,
)

HELD_OUT_DRAWS = 32
HELD_OUT_REAL = 24
REAL_PER_CLASS = 40
REAL_SEED = 1000  # no training set is rendered with it

COLOUR_CHECKS = {
    "a green apple": "green",
    "a red round apple": "red",
    "a ripe yellow banana": "yellow",
    "a fresh orange": "orange",
    "an orange with a greenish tinge": None,
    "a reddish banana": None,
    "a yellow apple": None,
}


def _hue(images) -> tuple[float, str]:
    hues, words = [], []
    for img in images:
        top = dominant_colours(img)[0]
        hues.append(top.hue_deg)
        words.append(hue_name(top.hue_deg, top.saturation, max(top.rgb) / 255))
    # Hue is circular: take the median of the hues shifted so that red is not split.
    shifted = [(h + 30) % 360 for h in hues]
    median = (statistics.median(shifted) - 30) % 360
    return round(median, 1), max(set(words), key=words.count)


def heldout_figures(imaginer: Imaginer, grey: FruitClassifier,
                    classifier: FruitClassifier) -> dict:
    """The held-out pairs' hue shares and kinds, as drawn."""
    rng = np.random.default_rng(2)
    pairs, right, right_grey, right_shape, pictures = {}, 0, 0, 0, 0
    for (kind, variant), hue in HELD_OUT_HUES.items():
        images, shapes = [], []
        for text in heldout_pair_captions(kind, variant):
            drawn, shown = imaginer.draw_with_shapes(text, HELD_OUT_DRAWS, rng)
            images += drawn
            shapes += shown
        shares = [imagined_colour_share(im, hue) for im in images]
        pair_right = sum(kind_of(label) == kind for label in classifier.predict(images))
        right += pair_right
        right_grey += sum(kind_of(label) == kind for label in grey.predict(images))
        right_shape += sum(kind_of(label) == kind for label in classifier.predict(shapes))
        pictures += len(images)
        pairs[f"{variant} {kind}"] = {"hue": hue, "share": round(statistics.median(shares), 3),
                                      "kind_accuracy": round(pair_right / len(images), 3)}
    return {"heldout_hue_share": round(statistics.median(p["share"] for p in pairs.values()), 3),
            "heldout_kind_accuracy": round(right / pictures, 4),
            "heldout_kind_accuracy_grey": round(right_grey / pictures, 4),
            "heldout_shape_kind_accuracy": round(right_shape / pictures, 4),
            "heldout_pairs": pairs,
            "heldout_real": real_heldout_kinds(grey, classifier)}


def real_heldout_kinds(grey: FruitClassifier, classifier: FruitClassifier) -> dict:
    """Real renders of the held-out pairs (24 each) under the same measures: what each judge
    makes of them, and how much of each real fruit is in its pair's hue band."""
    from sim_world.dataset import HELD_OUT, FruitStudio

    rng = np.random.default_rng(REAL_SEED)
    right = {"fruit_classifier": 0, "kind_classifier": 0}
    shares = {}
    with FruitStudio() as studio:
        for kind, variant in HELD_OUT:
            images = []
            for k in range(HELD_OUT_REAL):
                if k % 4 == 0:
                    studio.place(kind, variant, REAL_SEED + k)
                images.append(studio.shoot(rng, 64, 2, "elongated" if k % 2 else "sphere"))
            right["fruit_classifier"] += sum(kind_of(n) == kind for n in classifier.predict(images))
            right["kind_classifier"] += sum(kind_of(n) == kind for n in grey.predict(images))
            hue = HELD_OUT_HUES[(kind, variant)]
            shares[f"{variant} {kind}"] = round(statistics.median(
                imagined_colour_share(im, hue) for im in images), 3)
    return {**{k: round(v / (HELD_OUT_REAL * len(HELD_OUT)), 3) for k, v in right.items()},
            "hue_share": shares}


def real_accuracy(classifier: FruitClassifier, data_dir: Path | None) -> float:
    """The classifier on its held-out split of ``data_dir``, or on fresh renders."""
    if data_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            render_dataset(Path(tmp), DatasetConfig(per_class=REAL_PER_CLASS, seed=REAL_SEED))
            data = load_captioned_images(Path(tmp))
        test_idx = np.arange(len(data.classes))
    else:
        data = load_captioned_images(data_dir)
        _, test_idx = split(data, 0.2, int(classifier.info.get("seed", 0)))
    real = data.images[test_idx].permute(0, 2, 3, 1).numpy()
    predicted = classifier.predict(list(real))
    return float(np.mean([p == data.classes[i] for p, i in zip(predicted, test_idx,
                                                               strict=True)]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=None, help="a rendered set whose held-out split "
                        "the classifier is scored on (default: render a small one here)")
    parser.add_argument("--classifier", default=None, help="default: the shipped classifier")
    parser.add_argument("--checkpoint", default=None, help="default: the shipped generator")
    args = parser.parse_args()
    imaginer = Imaginer(Path(args.checkpoint) if args.checkpoint else None)
    rng = np.random.default_rng(0)
    # The generator's own pictures throughout (no critic): these figures measure it.
    imaginer.imagine("a fresh red round apple", 8, rng)  # warm up
    t1, t8 = [], []
    for _ in range(20):
        t0 = time.perf_counter()
        imaginer.imagine("a fresh red round apple", 1, rng)
        t1.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        imaginer.imagine("a fresh red round apple", 8, rng)
        t8.append((time.perf_counter() - t0) * 1e3)
    classifier_path = Path(args.classifier) if args.classifier else shipped_classifier()
    classifier = FruitClassifier.load(classifier_path)
    real_acc = real_accuracy(classifier, Path(args.data) if args.data else None)
    quality = class_accuracy(imaginer, classifier, captions_by_class(heldout_captions), 8,
                             seed=1)
    hues = {text: dict(zip(("hue_deg", "word"), _hue(imaginer.imagine(text, 8, rng)),
                           strict=True)) for text in COLOUR_CHECKS}
    info = imaginer.info
    result = {
        "imagine_1_ms": round(statistics.median(t1), 2),
        "imagine_8_ms": round(statistics.median(t8), 2),
        "classifier_real_accuracy": round(real_acc, 4),
        "imagined_class_accuracy": quality["accuracy"],
        "imagined_kind_accuracy": quality["kind_accuracy"],
        "imagined_class_accuracy_per_class": quality["per_class"],
        "hues": hues,
        **heldout_figures(imaginer, FruitClassifier.load(shipped_kind_classifier()), classifier),
        "colour_checks_passed": all(hues[t]["word"] == want for t, want in COLOUR_CHECKS.items()
                                    if want is not None),
        "train_minutes": info.get("train_minutes"),
        "checkpoint_steps": info.get("steps"),
        "checkpoint_width": info.get("spec", {}).get("width"),
        "checkpoint_model": info.get("spec", {}).get("model"),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
