"""GAN scores (the paper's Table 2) with the backbones this project has.

- Inception-style score: exp(E_x KL(p(y|x) || p(y))) with p(y|x) from the project's fruit
  classifier (8 classes, so at most 8), mean and spread over random splits;
- class accuracy: the share of imagined pictures the fruit classifier puts in their
  caption's class (the imagination issue's quality figure, and how kept exports are chosen);
- Frechet distance between Gaussians fitted to EfficientNet-Lite0 pooled features (1280-d,
  ImageNet weights) of imagined and of held-out real images.
Both generators imagine from the same captions, phrased as training never phrased them. The
numbers are NOT comparable with the paper's Inception-v3 ones (other networks, other classes,
64 x 64 renders; with a few hundred samples of 1280-d features the distance carries a large
bias, which the real-against-real row shows).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import linalg

from perception.fruit_classifier import FruitClassifier, split
from perception.gan_training import load_captioned_images
from perception.imagination import Imaginer
from perception.similarity import DeepSimilarity

NOT_COMPARABLE = ("not comparable with the paper's Inception-v3 scores: our classifier and "
                  "EfficientNet-Lite0 features, our 64 x 64 renders")


def inception_style_score(p: NDArray[np.float32], splits: int = 5) -> tuple[float, float]:
    """Mean and spread of exp(E KL(p(y|x) || p(y))) over random splits of the rows of ``p``.

    The rows are shuffled first (with a fixed seed): images often come grouped by class, and a
    split of one class has a one-class marginal.
    """
    rows = np.asarray(p, dtype=np.float64)[np.random.default_rng(0).permutation(len(p))]
    scores = []
    for part in np.array_split(rows, splits):
        marginal = part.mean(axis=0, keepdims=True)
        kl = (part * (np.log(part + 1e-12) - np.log(marginal + 1e-12))).sum(axis=1)
        scores.append(float(np.exp(kl.mean())))
    return float(np.mean(scores)), float(np.std(scores))


def class_accuracy(imaginer: Imaginer, classifier: FruitClassifier,
                   captions: dict[str, list[str]], per_caption: int = 8, seed: int = 0
                   ) -> dict[str, Any]:
    """How often the classifier gives imagined pictures their caption's class (as drawn).

    Args:
        imaginer: The generator under test.
        classifier: The fruit classifier (its classes name the captions' classes).
        captions: Class name to captions of it (``sim_world.dataset.captions_by_class``).
        per_caption: Pictures per caption.
        seed: Seeds the imagining.

    Returns:
        ``accuracy``, ``kind_accuracy`` (only the last word, apple / banana / orange, must
        match) and ``per_class``.
    """
    rng = np.random.default_rng(seed)
    hits = kind_hits = total = 0
    per_class = {}
    for name, texts in captions.items():
        labels = [label for text in texts
                  for label in classifier.predict(imaginer.imagine(text, per_caption, rng))]
        good = sum(label == name for label in labels)
        kind_hits += sum(label.split()[-1] == name.split()[-1] for label in labels)
        per_class[name] = round(good / len(labels), 3)
        hits += good
        total += len(labels)
    return {"accuracy": round(hits / total, 4), "kind_accuracy": round(kind_hits / total, 4),
            "per_class": per_class}


def frechet_distance(a: NDArray[np.float32], b: NDArray[np.float32]) -> float:
    """Frechet distance between Gaussians fitted to two feature sets (rows are samples)."""
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root = np.real(linalg.sqrtm(cov_a @ cov_b))
    return float(((mu_a - mu_b) ** 2).sum() + np.trace(cov_a + cov_b - 2 * root))


def gan_scores(generators: dict[str, Path | None], captions: list[str], data_dir: Path,
               classifier_path: Path, per_caption: int = 8) -> dict[str, Any]:
    """Scores of each named generator (None: the shipped generator), and of the real renders.

    Args:
        generators: Name to exported generator.
        captions: What each generator imagines (e.g. sim_world.dataset.heldout_caption_set).
        data_dir: The captioned data set the classifier's held-out split comes from.
        classifier_path: The fruit classifier.
        per_caption: Pictures per caption.
    """
    classifier = FruitClassifier.load(classifier_path)
    similarity = DeepSimilarity()
    data = load_captioned_images(data_dir)
    train_idx, test_idx = split(data, 0.2, int(classifier.info.get("seed", 0)))
    real = list(data.images[test_idx].permute(0, 2, 3, 1).numpy())
    other = list(data.images[train_idx[:len(test_idx)]].permute(0, 2, 3, 1).numpy())
    real_features = similarity.features(real, unit=False)
    score, spread = inception_style_score(classifier.probabilities(real))
    out: dict[str, Any] = {"real": {
        "inception_style_score": round(score, 3), "spread": round(spread, 3),
        "frechet_distance": round(frechet_distance(similarity.features(other, unit=False),
                                                   real_features), 2),
        "images": len(real), "note": "held-out renders; their distance is to as many "
                                     "training renders"}}
    for name, path in generators.items():
        imaginer = Imaginer(path)
        rng = np.random.default_rng(0)
        images = [im for caption in captions
                  for im in imaginer.imagine(caption, per_caption, rng)]
        score, spread = inception_style_score(classifier.probabilities(images))
        out[name] = {
            "inception_style_score": round(score, 3), "spread": round(spread, 3),
            "frechet_distance": round(frechet_distance(similarity.features(images, unit=False),
                                                       real_features), 2),
            "images": len(images), "model": imaginer.info.get("spec", {}).get("model"),
            "steps": imaginer.info.get("steps"), "batch": imaginer.info.get("batch"),
            "train_minutes": imaginer.info.get("train_minutes"),
            "checkpoint": str(path) if path else "shipped"}
    out["comparable_with_the_paper"] = False
    out["note"] = NOT_COMPARABLE
    return out
