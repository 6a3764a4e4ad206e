"""The imagination service: description in, imagined 64 x 64 pictures out.

:class:`Imaginer` loads a generator checkpoint once (the one shipped in the package by
default) and the text encoder once, then draws ``n`` pictures of a description with noise
from the caller's seeded generator. It runs under ``torch.inference_mode`` and returns
plain uint8 arrays.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from perception.errors import CheckpointError
from perception.gan_models import GanSpec, spec_of
from perception.gan_training import load_generator
from perception.text_encoder import TextEncoder, text_codes

SHIPPED_CHECKPOINT = "tigan.safetensors"


class DescriptionError(ValueError):
    """An empty or unusable description."""


def shipped_checkpoint() -> Path:
    """The trained TI-GAN that ships inside the package."""
    return Path(str(resources.files("perception") / "checkpoints" / SHIPPED_CHECKPOINT))


def check_description(text: str) -> str:
    """The description with white space folded; raises DescriptionError if it is empty."""
    if not isinstance(text, str) or not text.strip():
        raise DescriptionError("the description is empty; say what to imagine, e.g. "
                               "\"a fresh red round apple\"")
    return " ".join(text.split())


CA_SCALE = 0.5
"""How far the text code strays from the caption's mean when imagining (1: StackGAN's draw).

With an earlier shipped checkpoint (3000 steps, moving average, before the colour code) 0.5
against 1.0: validation (benchmarks/select_generator.py's captions) 0.854 against 0.810, kind
0.992 against 0.950;
held-out phrasings 0.694 at both, kind 0.984 against 0.939. It was chosen with the previous
checkpoint: on 576 pictures of held-out phrasings (one noise sequence) the share given the
caption's class was 0.696 at 1.0, 0.717 at 0.7, 0.703
at 0.5 and 0.693 at 0.3; fresh bananas 0.62, 0.78, 0.85, 0.86, rotten apples 0.31, 0.22, 0.10,
0.06; benchmarks/imagination.py at 0.5: 0.682 (0.668 at 1.0), kind 0.946 (0.925). In the
evaluation's standard and disambiguation suites (3 seeds, imagination) 0.5 fetched 8 and 4 of
12 where 1.0 fetched 7 and 3, and the absent suite stayed at 12 of 12. Bananas gain most:
the mean code is a cleaner crescent than most draws around it."""


class Imaginer:
    """Draws pictures of descriptions with a trained generator.

    Args:
        checkpoint: A generator checkpoint (default: the shipped TI-GAN).
        expect: If given, the checkpoint must be this architecture and width.
        ca_scale: See :data:`CA_SCALE`.

    Raises:
        CheckpointError: If the checkpoint is missing, corrupt or of the wrong kind.
    """

    def __init__(self, checkpoint: Path | None = None, expect: GanSpec | None = None,
                 ca_scale: float = CA_SCALE) -> None:
        if not 0.0 <= ca_scale <= 2.0:
            raise ValueError(f"ca_scale {ca_scale}: allowed 0..2")
        self.ca_scale = ca_scale
        path = checkpoint or shipped_checkpoint()
        self.generator, self.info = load_generator(path, expect)
        self.checkpoint = path
        self.spec: GanSpec = spec_of(self.generator)
        self._encoder: TextEncoder | None = None

    def _encode(self, texts: list[str]) -> torch.Tensor:
        if self._encoder is None:
            from perception.text_encoder import shared_encoder

            self._encoder = shared_encoder()
        return torch.from_numpy(text_codes(self._encoder, texts, self.spec.text_code))

    def imagine(self, text: str, n: int, rng: np.random.Generator) -> list[NDArray[np.uint8]]:
        """``n`` pictures of ``text``: (64, 64, 3) uint8 RGB each.

        Args:
            text: The description, e.g. "a fresh ripe orange".
            n: How many pictures (1..64).
            rng: Source of the noise (and of the conditioning-augmentation draw).

        Raises:
            DescriptionError: If the text is empty.
            ValueError: If n is out of range.
        """
        text = check_description(text)
        if not 1 <= n <= 64:
            raise ValueError(f"n must be 1..64, got {n}")
        embedding = self._encode([text]).expand(n, -1)
        noise = torch.from_numpy(rng.standard_normal((n, self.spec.noise_dim)).astype(np.float32))
        seed = int(rng.integers(0, 2**31 - 1))
        with torch.inference_mode():
            torch.manual_seed(seed)  # the conditioning-augmentation draw
            images, _, _ = self.generator(noise, embedding, sample_ca=True,
                                          ca_scale=self.ca_scale)
        pixels = ((images.float().clamp(-1, 1) + 1) * 127.5).round().byte()
        return [p.permute(1, 2, 0).numpy().copy() for p in pixels]


def grid(images: list[NDArray[np.uint8]], columns: int = 8) -> NDArray[np.uint8]:
    """Tile images (H, W, 3) into one picture, row by row."""
    if not images:
        raise ValueError("no images to tile")
    h, w, _ = images[0].shape
    rows = -(-len(images) // columns)
    cols = min(columns, len(images))
    out = np.full((rows * h, cols * w, 3), 255, dtype=np.uint8)
    for i, img in enumerate(images):
        r, c = divmod(i, columns)
        out[r * h : (r + 1) * h, c * w : (c + 1) * w] = img
    return out


__all__ = ["CheckpointError", "DescriptionError", "Imaginer", "grid", "shipped_checkpoint"]
