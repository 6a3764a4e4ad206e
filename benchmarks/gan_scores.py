"""GAN scores (the paper's Table 2) with the backbones we have: TI-GAN against GAN-CLS.

- ``inception_style_score``: exp(E_x KL(p(y|x) || p(y))) with p(y|x) from the project's fruit
  classifier (8 classes, so at most 8), mean and spread over 5 splits of the imagined images;
- ``frechet_distance``: between EfficientNet-Lite0 pooled features (1280-d, ImageNet weights)
  of the imagined images and of the held-out real renders.
Both models imagine from the same captions, phrased as training never phrased them (8 classes x
3 attribute draws x 3 phrasings x 8 pictures). These are NOT comparable with the paper's
Inception-v3 numbers (other network, other classes, 64 x 64 renders): compare the rows here
with each other, and with the real renders' own row.

    .venv/bin/python benchmarks/gan_scores.py [--gancls FILE] [--tigan FILE] [--data DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy import linalg

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from perception.fruit_classifier import FruitClassifier, split  # noqa: E402
from perception.gan_training import load_captioned_images  # noqa: E402
from perception.imagination import Imaginer, shipped_checkpoint  # noqa: E402
from perception.similarity import DeepSimilarity  # noqa: E402
from sim_world.dataset import TRAINING_CLASSES, attributes_for, heldout_captions  # noqa: E402


def inception_style_score(p: np.ndarray, splits: int = 5) -> tuple[float, float]:
    """Mean and spread of exp(E KL(p(y|x) || p(y))) over random splits of the rows of ``p``.

    The rows are shuffled first (with a fixed seed): the images come grouped by class, and a
    split of one class has a one-class marginal.
    """
    scores = []
    p = p[np.random.default_rng(0).permutation(len(p))]
    for part in np.array_split(p, splits):
        marginal = part.mean(axis=0, keepdims=True)
        kl = (part * (np.log(part + 1e-12) - np.log(marginal + 1e-12))).sum(axis=1)
        scores.append(float(np.exp(kl.mean())))
    return float(np.mean(scores)), float(np.std(scores))


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to two feature sets."""
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root, _ = linalg.sqrtm(cov_a @ cov_b, disp=False)
    root = np.real(root)
    return float(((mu_a - mu_b) ** 2).sum() + np.trace(cov_a + cov_b - 2 * root))


def imagined(imaginer: Imaginer, rng: np.random.Generator) -> list[np.ndarray]:
    """Pictures of held-out phrasings of every training class."""
    images: list[np.ndarray] = []
    for kind, variant in TRAINING_CLASSES.values():
        for draw in range(3):
            attrs = attributes_for(kind, variant, 1.0, np.random.default_rng([7, draw]))
            for caption in heldout_captions(attrs):
                images += imaginer.imagine(caption, 8, rng)
    return images


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tigan", default=None, help="default: the shipped TI-GAN")
    parser.add_argument("--gancls", default="runs/train_cls/gancls.safetensors",
                        help="a GAN-CLS trained with `imagine train --model gancls`")
    parser.add_argument("--data", default="runs/dataset")
    args = parser.parse_args()
    classifier = FruitClassifier.load(shipped_checkpoint().with_name(
        "fruit_classifier.safetensors"))
    similarity = DeepSimilarity()
    data = load_captioned_images(Path(args.data))
    train_idx, test_idx = split(data, 0.2, int(classifier.info.get("seed", 0)))
    real = list(data.images[test_idx].permute(0, 2, 3, 1).numpy())
    real_train = list(data.images[train_idx[:len(test_idx)]].permute(0, 2, 3, 1).numpy())
    real_features = similarity.features(real, unit=False)
    result: dict[str, object] = {}
    score, spread = inception_style_score(classifier.probabilities(real))
    result["real_heldout"] = {
        "inception_style_score": round(score, 3), "spread": round(spread, 3),
        "frechet_distance": round(frechet_distance(
            similarity.features(real_train, unit=False), real_features), 2),
        "note": "real renders: their score, and the distance of as many training renders"}
    for name, path in (("tigan", args.tigan), ("gancls", args.gancls)):
        imaginer = Imaginer(Path(path) if path else None)
        images = imagined(imaginer, np.random.default_rng(0))
        score, spread = inception_style_score(classifier.probabilities(images))
        result[name] = {
            "inception_style_score": round(score, 3), "spread": round(spread, 3),
            "frechet_distance": round(frechet_distance(
                similarity.features(images, unit=False), real_features), 2),
            "images": len(images), "steps": imaginer.info.get("steps"),
            "batch": imaginer.info.get("batch"),
            "train_minutes": imaginer.info.get("train_minutes"),
            "checkpoint": str(path or shipped_checkpoint())}
    result["comparable_with_the_paper"] = False
    print(json.dumps(result))


if __name__ == "__main__":
    main()
