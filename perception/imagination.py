"""The imagination service: description in, imagined 64 x 64 pictures out.

:class:`Imaginer` loads a generator checkpoint once (the one shipped in the package by
default) and the text encoder once, then draws ``n`` pictures of a description with noise
from the caller's seeded generator. It runs under ``torch.inference_mode`` and returns
plain uint8 arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from perception.colours import WORD_HUES, hue_centre, named_share, object_mask, recoloured
from perception.errors import CheckpointError
from perception.fruit_classifier import FruitClassifier, kind_of
from perception.gan_models import FactorisedGenerator, GanSpec, spec_of
from perception.gan_training import load_generator
from perception.text_encoder import TextEncoder, colour_words, text_codes

SHIPPED_CHECKPOINT = "factorised.safetensors"


class DescriptionError(ValueError):
    """An empty or unusable description."""


def shipped_checkpoint() -> Path:
    """The trained generator a mission uses, shipped inside the package (the factorised one)."""
    return Path(str(resources.files("perception") / "checkpoints" / SHIPPED_CHECKPOINT))


def shipped_tigan() -> Path:
    """The shipped TI-GAN, the factorised generator's shape stage."""
    return shipped_checkpoint().with_name("tigan.safetensors")


def check_description(text: str) -> str:
    """The description with white space folded; raises DescriptionError if it is empty."""
    if not isinstance(text, str) or not text.strip():
        raise DescriptionError("the description is empty; say what to imagine, e.g. "
                               "\"a fresh red round apple\"")
    return " ".join(text.split())


KIND_ROUNDS = 4
"""Pools an imaginer with a critic draws at most to find pictures of the described kind."""

CA_SCALE = 0.5
"""How far the text code strays from the caption's mean when imagining (1: StackGAN's draw).

Below 1 the code keeps nearer the caption's mean, which draws a kind's shape more cleanly
than most codes around it (a banana's crescent most of all); measured:
``imagined_class_accuracy`` of benchmarks/imagination.py."""


class Imaginer:
    """Draws pictures of descriptions with a trained generator.

    Args:
        checkpoint: A generator checkpoint (default: the shipped one).
        expect: If given, the checkpoint must be this architecture and width.
        ca_scale: See :data:`CA_SCALE`.
        critic: A classifier of the training classes that ranks a pool's draws
            (:func:`keep_said_colours`): of those that show the words' hues equally, the
            likelier the class the description asks for (:func:`described_class`), the
            better. None: the generator's order.
        kinds: A classifier whose classes end in a kind (:func:`kind_of`) that keeps draws of
            the described kind only; None: every kind is kept. It judges the factorised
            generator's shape stage's own picture, drawn from the words without their
            colours (so in its kind's own colours, as the classifier knows it), and any
            other generator's picture itself.
        paint: Paint a kept picture whose object does not show the one hue the words give
            the whole object (:func:`paint_said_colour`): the rule a generator that cannot
            draw unseen pairs (the TI-GAN) needs, never the factorised generator's.

    Raises:
        CheckpointError: If the checkpoint is missing, corrupt or of the wrong kind.
    """

    def __init__(self, checkpoint: Path | None = None, expect: GanSpec | None = None,
                 ca_scale: float = CA_SCALE, critic: FruitClassifier | None = None,
                 kinds: FruitClassifier | None = None, paint: bool = False) -> None:
        if not 0.0 <= ca_scale <= 2.0:
            raise ValueError(f"ca_scale {ca_scale}: allowed 0..2")
        self.ca_scale = ca_scale
        path = checkpoint or shipped_checkpoint()
        self.generator, self.info = load_generator(path, expect)
        self.checkpoint = path
        self.spec: GanSpec = spec_of(self.generator)
        self._encoder: TextEncoder | None = None
        self.critic = critic
        self.kinds = kinds
        self.paint = paint

    def _encode(self, texts: list[str]) -> torch.Tensor:
        if self._encoder is None:
            from perception.text_encoder import shared_encoder

            self._encoder = shared_encoder()
        return torch.from_numpy(text_codes(self._encoder, texts, self.spec.text_code))

    def imagine(self, text: str, n: int, rng: np.random.Generator, pool: int | None = None
                ) -> list[NDArray[np.uint8]]:
        """``n`` pictures of ``text``, as the generator draws them: (64, 64, 3) uint8 RGB each.

        Args:
            text: The description, e.g. "a fresh ripe orange".
            n: How many pictures (1..64).
            rng: Source of the noise (and of the conditioning-augmentation draw).
            pool: Draw this many (n..64) and keep the n that the description's colour words,
                then the critic, fit best (:func:`keep_said_colours`); None or n: keep every
                draw. A description with nothing to choose by (no hue, and no class the
                critic knows) draws only n, the pictures it would without a pool. With a
                kind judge (``kinds``), a draw it takes for another kind
                than the description's is never kept while the pool holds enough of the
                right kind; another pool is drawn when it does not (:data:`KIND_ROUNDS`
                pools at most, then the last pool as drawn).

        Raises:
            DescriptionError: If the text is empty.
            ValueError: If n or pool is out of range.
        """
        text = check_description(text)
        if not 1 <= n <= 64:
            raise ValueError(f"n must be 1..64, got {n}")
        pool = n if pool is None else pool
        if not n <= pool <= 64:
            raise ValueError(f"pool must be {n}..64 (at least the {n} pictures kept), got {pool}")
        wanted = None if self.critic is None else described_class(text, self.critic.classes)
        if not said_hues(text) and wanted is None:
            pool = n  # nothing to choose by: draw only what is kept
        from perception.command import object_of

        drawn = self._pool(text, n, pool, rng, object_of(text))
        likelihood = None
        if self.critic is not None and wanted is not None and pool > n:
            likelihood = self.critic.probabilities(drawn)[
                :, self.critic.classes.index(wanted)].tolist()
        kept = keep_said_colours(drawn, text, n, likelihood=likelihood)
        hue = said_colour(text) if self.paint else None
        return kept if hue is None else [paint_said_colour(image, hue) for image in kept]

    def _pool(self, text: str, n: int, pool: int, rng: np.random.Generator, kind: str | None
              ) -> list[NDArray[np.uint8]]:
        """The draws to rank: of the described kind, if the kind judge can tell (see imagine).

        With no colour words, the appearance stage has no colour to paint, and what it learnt
        for none is the mean of every colour the kind comes in (a brown apple, an olive
        banana); the shape stage draws colours real fruit of the kind have, so its pictures
        join the pool and the critic ranks the two stages' draws together.
        """
        both = not said_hues(text) and isinstance(self.generator, FactorisedGenerator)
        drawn, shapes = self.draw_with_shapes(text, pool, rng)
        candidates = [*drawn, *shapes] if both else drawn
        if self.kinds is None or kind is None:
            return candidates
        right: list[NDArray[np.uint8]] = []
        for round_ in range(KIND_ROUNDS):
            if round_:
                drawn, shapes = self.draw_with_shapes(text, pool, rng)
                candidates = [*drawn, *shapes] if both else drawn
            kinds = self.kinds.predict(shapes)
            right += [im for im, name in zip(candidates, kinds * (2 if both else 1), strict=True)
                      if kind_of(name) == kind]
            if len(right) >= n:
                return right
        return candidates  # the generator cannot draw the kind: the last pool, ranked as usual

    def _draw(self, text: str, n: int, rng: np.random.Generator) -> list[NDArray[np.uint8]]:
        return self.draw_with_shapes(text, n, rng)[0]

    def draw_with_shapes(self, text: str, n: int, rng: np.random.Generator
                          ) -> tuple[list[NDArray[np.uint8]], list[NDArray[np.uint8]]]:
        """``n`` pictures, and what shows their kind (the shape stage's, or the pictures).

        For the factorised generator, its shape stage's pictures
        (:class:`perception.gan_models.Stages`); for any other, the pictures themselves.
        """
        embedding = self._encode([text]).expand(n, -1)
        noise = torch.from_numpy(rng.standard_normal((n, self.spec.noise_dim)).astype(np.float32))
        seed = int(rng.integers(0, 2**31 - 1))
        with torch.inference_mode():
            torch.manual_seed(seed)  # the conditioning-augmentation draw
            if isinstance(self.generator, FactorisedGenerator):
                stages = self.generator.stages(noise, embedding, sample_ca=True,
                                               ca_scale=self.ca_scale)
                images, scenes = stages.image, stages.scene
            else:
                images, _, _ = self.generator(noise, embedding, sample_ca=True,
                                              ca_scale=self.ca_scale)
                scenes = images
        pictures = _uint8(images)
        return pictures, (pictures if scenes is images else _uint8(scenes))


def _uint8(images: torch.Tensor) -> list[NDArray[np.uint8]]:
    pixels = ((images.float().clamp(-1, 1) + 1) * 127.5).round().byte()
    return [p.permute(1, 2, 0).numpy().copy() for p in pixels]


def said_hues(text: str) -> frozenset[str]:
    """The hue names (:func:`perception.colours.hue_name`) the description's colour words say.

    "an orange with a greenish tinge" -> {"green"}; "a fresh ripe orange" -> {} (the fruit's
    name is not a colour word, :data:`perception.command.COLOUR_WORDS`).
    """
    return frozenset(WORD_HUES[w] for w in colour_words(text).split() if w in WORD_HUES)


SAID_SHARE = 0.5
"""A draw with this share of its object in the hues the words name shows them; among such
draws the critic's order stands (the generator's, without a critic), and a picture that
shows it is not painted (:func:`paint_said_colour`). Without the bound the ranking goes on
among draws that all show the hue, to the most extreme (the greenest, darkest) pictures. A
tinge covers well under half of the fruit, so draws of a tinged description stay under the
bound and are ranked all the way."""


def keep_said_colours(images: list[NDArray[np.uint8]], text: str, n: int,
                      enough: float = SAID_SHARE, likelihood: Sequence[float] | None = None
                      ) -> list[NDArray[np.uint8]]:
    """The ``n`` pictures whose objects carry most of the hues the description names.

    A reranking of the generator's draws by how well they agree with the words, in the way
    DALL-E keeps the draws CLIP ranks first; here the agreement is the share of the object's
    pixels (:func:`perception.colours.named_share`) in a hue that a colour word of the
    description names (:func:`said_hues`), counted up to ``enough`` (:data:`SAID_SHARE`).
    The sentence embedding carries kinds far more than colours (DESIGN.md), so the words'
    colours are checked on the picture itself. Draws tied on the share (every draw of a
    description that names no hue) are ranked by ``likelihood``, one number per draw (the
    critic's probability of the described class), or else keep their order; the kept
    pictures are returned in the order they were drawn.
    """
    if likelihood is not None and len(likelihood) != len(images):
        raise ValueError(f"{len(likelihood)} likelihoods for {len(images)} pictures")
    hues = said_hues(text)
    if len(images) <= n or (not hues and likelihood is None):
        return images[:n]
    shares = [min(enough, named_share(image, hues)) if hues else 0.0 for image in images]
    second = likelihood if likelihood is not None else [0.0] * len(images)
    order = sorted(range(len(images)), key=lambda i: (-shares[i], -second[i]))[:n]
    return [images[i] for i in sorted(order)]


def described_class(text: str, classes: Sequence[str]) -> str | None:
    """The training class a description asks for, of ``classes``, or None.

    Its kind (:func:`perception.command.object_of`) and: "rotten <kind>" if a word says it
    is rotten (:data:`perception.command.ROTTEN_WORDS`), "green <kind>" if green is its one
    colour (:func:`said_colour`), else "fresh <kind>"; a class the classifier lacks ("green
    orange") falls back to the fresh one. "the rotten banana" -> "rotten banana"; "a
    reddish fresh banana" -> "fresh banana"; "a red thing" -> None.
    """
    from perception.command import ROTTEN_WORDS, object_of, words_of

    kind = object_of(text)
    if kind is None:
        return None
    if set(words_of(text)) & set(ROTTEN_WORDS):
        name = f"rotten {kind}"
    elif said_colour(text) == "green":
        name = f"green {kind}"
    else:
        name = f"fresh {kind}"
    if name not in classes:
        name = f"fresh {kind}"
    return name if name in classes else None


TINGE_WORDS: tuple[str, ...] = ("tinge",)
"""Nouns after which a colour word names part of the object, not all of it ("an orange with a
greenish tinge" is an orange, with some green)."""


def said_colour(text: str) -> str | None:
    """The one hue name the description gives the whole object, or None.

    "a reddish fresh banana" -> "red"; "a yellow apple" -> "yellow"; None when it names no
    hue, two ("a red and green apple"), or its hue only as a tinge ("an orange with a
    greenish tinge": the orange's own colour stays, :data:`TINGE_WORDS`).
    """
    from perception.command import words_of

    words = words_of(text)
    hues = {WORD_HUES[w] for w, after in zip(words, [*words[1:], ""], strict=True)
            if w in WORD_HUES and after not in TINGE_WORDS}
    return next(iter(hues)) if len(hues) == 1 else None


def paint_said_colour(image: NDArray[np.uint8], hue: str, enough: float = SAID_SHARE
                      ) -> NDArray[np.uint8]:
    """The picture with its object painted ``hue`` unless it already shows it.

    The TI-GAN draws a kind in the colours it was trained on: a banana it never saw red comes
    out yellow or orange-brown whatever the words say, because MiniLM carries kinds far more
    than colours (DESIGN.md). This rule gives the object's pixels
    (:func:`perception.colours.object_mask`), where under ``enough`` (:data:`SAID_SHARE`) of
    them show ``hue``, the middle of its hue band (:func:`perception.colours.hue_centre`),
    keeping their saturation and value. A picture that shows the hue on at least ``enough``
    of its object is returned as drawn.
    """
    mask = object_mask(image)[0]
    if named_share(image, frozenset({hue}), mask) >= enough:
        return image
    return recoloured(image, mask, hue_centre(hue))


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


__all__ = ["CheckpointError", "DescriptionError", "Imaginer", "described_class", "grid",
           "keep_said_colours", "paint_said_colour", "said_colour", "said_hues",
           "shipped_checkpoint", "shipped_tigan"]
