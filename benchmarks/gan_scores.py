"""GAN scores (the paper's Table 2) with our backbones: our generators against GAN-CLS.

Prints, as one JSON object on its last line, perception.gan_scores.gan_scores for the shipped
TI-GAN, the factorised generator shipped beside it, and a GAN-CLS
trained with the same budget (`imagine train --model gancls --steps 3000 --batch 32 --data
DIR --out FILE`; ``--gancls`` names FILE; left out, with a note, where the file is missing),
and the real renders' own row. Not comparable with the paper's Inception-v3 numbers (see the
module).

    .venv/bin/python benchmarks/gan_scores.py [--gancls FILE] [--tigan FILE] [--data DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.services import shipped_classifier  # noqa: E402
from perception.gan_scores import gan_scores  # noqa: E402
from perception.imagination import shipped_tigan  # noqa: E402
from sim_world.dataset import heldout_caption_set  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factorised", default=None, help="default: the shipped (factorised) "
                        "generator")
    parser.add_argument("--tigan", default=str(shipped_tigan()), help="default: the TI-GAN "
                        "shipped beside it, its shape stage")
    parser.add_argument("--gancls", default="runs/train_cls7/gancls.safetensors")
    parser.add_argument("--data", default="runs/dataset")
    args = parser.parse_args()
    generators: dict[str, Path | None] = {
        "factorised": Path(args.factorised) if args.factorised else None,
        "tigan": Path(args.tigan)}
    missing = [name for name, path in (("gancls", Path(args.gancls)),) if not path.is_file()]
    if not missing:
        generators["gancls"] = Path(args.gancls)
    result = gan_scores(generators, heldout_caption_set(), Path(args.data),
                        shipped_classifier())
    result["left_out"] = {name: f"{args.gancls} does not exist" for name in missing}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
