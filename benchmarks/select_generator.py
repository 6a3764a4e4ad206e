"""Choose among the generators one training run kept (``imagine train --keep-exports``).

Each kept export imagines a validation set of captions: the training phrasings
(``sim_world.dataset.captions_for``) of attribute draws the test never uses (seed 11; the
imagination benchmark's held-out phrasings use seed 7), 8 pictures per caption; the fruit
classifier labels them. Prints one line per export and, as one JSON object on the last line,
every export's validation accuracy and the best one. Copy the best (and its ``.json``) to
ship it; the benchmark then measures it on the held-out phrasings.

    .venv/bin/python benchmarks/select_generator.py RUN/tigan_samples
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.services import shipped_classifier  # noqa: E402
from perception.fruit_classifier import FruitClassifier  # noqa: E402
from perception.gan_scores import class_accuracy  # noqa: E402
from perception.imagination import Imaginer  # noqa: E402
from sim_world.dataset import captions_by_class, captions_for  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("samples", help="a training run's *_samples folder")
    parser.add_argument("--classifier", default=None, help="default: the shipped classifier")
    parser.add_argument("--from-step", type=int, default=0, help="only exports from this step")
    args = parser.parse_args()
    exports = sorted(Path(args.samples).glob("generator_step*.safetensors"))
    exports = [e for e in exports if int(e.stem.removeprefix("generator_step")) >= args.from_step]
    if not exports:
        sys.exit(f"{args.samples}: no generator_step*.safetensors (train with --keep-exports)")
    classifier = FruitClassifier.load(Path(args.classifier) if args.classifier else
                                      shipped_classifier())
    captions = captions_by_class(captions_for, draws=2, seed=11)
    rows = {}
    for path in exports:
        quality = class_accuracy(Imaginer(path), classifier, captions, 8, seed=2)
        rows[path.name] = quality
        print(path.name, quality["accuracy"], quality["kind_accuracy"], flush=True)
    best = max(rows, key=lambda name: (rows[name]["accuracy"], name))
    print(json.dumps({"validation": rows, "best": best}))


if __name__ == "__main__":
    main()
