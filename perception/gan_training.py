"""Training the text-to-image GANs on a folder of captioned images; checkpoints as safetensors.

Loss: the matching-aware discriminator of GAN-CLS (Reed et al. 2016), in three passes:
real image with its caption -> 1, real image with a caption of another class -> 0, generated
image with its caption -> 0 (the last two halved). The mismatched caption is any of the other
image's captions, and a share of them (``hard_negatives``) comes from the classes whose
captions read most alike (a rotten apple's: fresh and green apples): see
:class:`MismatchSampler`. The generator wants its images judged real
for their caption, also for interpolations of two captions' embeddings (GAN-INT, beta 0.5),
plus the conditioning-augmentation KL term. Adam, lr 2e-4, beta1 0.5, batch 64.

The exported generator is an exponential moving average of the trained one's weights
(``ema_decay``; Karras et al. 2018, Yazici et al. 2019): the sampled pictures stop jumping
with each step's gradient, for one weighted sum of the weights per step.

With ``aux_weight`` (TI-GAN only) the discriminator also learns the class of real images
(under both their own and a mismatched caption, so that the head reads the picture, not the
words), and the generator is asked for pictures of its caption's class (TAC-GAN).

On the CPU, bf16 autocast and the channels-last memory layout are on by default (``bf16``,
``channels_last``): both make a training step faster.

Checkpoints never use pickle: tensors go in safetensors files and everything else in their
JSON metadata. A training state (``*.state.safetensors``) holds both networks and both
optimisers, to resume; the exported model holds the generator only, with a JSON sidecar.
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from safetensors import SafetensorError
from safetensors.torch import load_file, safe_open, save_file

from perception.errors import CheckpointError, DatasetError
from perception.gan_models import GanSpec, build, build_generator, kl_loss, spec_of

FORMAT = "robot-can-imagine/gan/v1"
__all__ = ["CheckpointError", "DatasetError"]


@dataclass
class CaptionedImages:
    """A training set in memory.

    Attributes:
        images: (N, 3, 64, 64) uint8.
        captions: Per image, its captions.
        classes: Per image, its class name.
        source: The folder.
        masks: (N, 1, 64, 64) uint8 object masks (255 on the object), where every line of
            captions.jsonl names one; else None.
    """

    images: torch.Tensor
    captions: list[list[str]]
    classes: list[str]
    source: Path
    masks: torch.Tensor | None = None

    @property
    def class_names(self) -> list[str]:
        """Distinct class names in first-seen order."""
        return list(dict.fromkeys(self.classes))


def load_captioned_images(folder: Path, size_px: int = 64) -> CaptionedImages:
    """Read ``folder/captions.jsonl`` and its images (resized to ``size_px`` if needed).

    Raises:
        DatasetError: With the file and line at fault.
    """
    index = folder / "captions.jsonl"
    if not index.is_file():
        raise DatasetError(f"{folder}: no captions.jsonl; make one with `imagine dataset --out "
                           f"{folder}` or give a folder with images/ and captions.jsonl")
    images, captions, classes, masks = [], [], [], []
    for n, line in enumerate(index.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            rel, caps, cls = row["path"], row["captions"], row["class"]
        except (json.JSONDecodeError, KeyError, TypeError) as e:
            raise DatasetError(f"{index}:{n}: needs JSON with path, captions, class ({e})") from e
        if not (isinstance(caps, list) and caps and all(isinstance(c, str) and c.strip()
                                                        for c in caps)):
            raise DatasetError(f"{index}:{n}: captions must be a non-empty list of strings")
        try:
            with Image.open(folder / rel) as img:
                rgb = img.convert("RGB")
                if rgb.size != (size_px, size_px):
                    rgb = rgb.resize((size_px, size_px), Image.Resampling.LANCZOS)
                images.append(np.asarray(rgb))
            if isinstance(row.get("mask"), str):
                masks.append(_read_mask(folder / row["mask"], size_px))
        except (OSError, ValueError) as e:
            raise DatasetError(f"{index}:{n}: cannot read image {rel} or its mask ({e})") from e
        captions.append([str(c) for c in caps])
        classes.append(str(cls))
    if len(images) < 2:
        raise DatasetError(f"{index}: needs at least two images, found {len(images)}")
    if len(set(classes)) < 2:
        raise DatasetError(f"{index}: needs at least two classes for mismatched captions")
    tensor = torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).contiguous()
    mask_tensor = (torch.from_numpy(np.stack(masks))[:, None].contiguous()
                   if len(masks) == len(images) else None)
    return CaptionedImages(tensor, captions, classes, folder, mask_tensor)


def _read_mask(path: Path, size_px: int) -> np.ndarray:
    """(size_px, size_px) uint8 mask from a greyscale image file."""
    with Image.open(path) as img:
        grey = img.convert("L")
        if grey.size != (size_px, size_px):
            grey = grey.resize((size_px, size_px), Image.Resampling.BILINEAR)
        return np.asarray(grey)


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (Adam, beta1 0.5, as the paper).

    Attributes:
        spec: Architecture and width.
        steps: Optimiser steps (one D and one G update each).
        batch: Batch size (below the paper's 64, so that twice the steps fit in the same
            CPU time).
        lr: Learning rate (of both networks unless ``lr_d`` is set).
        lr_d: The discriminator's learning rate, if different.
        beta1: Adam beta1.
        augment_text: Conditioning augmentation (sample the text code) while training.
        mode_seeking: Weight of the mode-seeking term (Mao et al., MSGAN, 2019): two noises
            for one caption should give two different pictures (0 turns it off); without it
            the generator learns to ignore the noise.
        seed: The one seed.
        gan_int: Also train the generator on interpolated captions.
        kl_weight: Weight of the conditioning-augmentation KL term (below StackGAN's 2.0,
            which pulls the codes of unit-norm MiniLM embeddings onto the prior, so that the
            generator ignores the text).
        bf16: Autocast to bfloat16 on the CPU.
        channels_last: Use the channels-last memory layout.
        sample_every: Steps between sample grids.
        checkpoint_every: Steps between training-state checkpoints.
        aux_weight: Weight of the auxiliary class losses (TI-GAN only; 0 turns them off).
        augment_translation: DiffAugment shift, as a share of the side (0: off; the
            paper uses 0.125).
        augment_cutout: DiffAugment cut-out square, as a share of the side (0: off;
            the paper uses 0.5).
        ema_decay: Decay of the exported generator's moving average of weights (0: export
            the trained weights themselves). Early steps average over a shorter window,
            ``min(ema_decay, (1 + step) / (10 + step))``, so that the first exports are not
            the random initialisation.
        keep_exports: Also keep each interval's exported generator beside the samples
            (``generator_stepNNNNNN.safetensors``), to choose among them afterwards; the
            ``out`` file is always the last.
        hard_negatives: Share of mismatched captions drawn from the two classes nearest
            in caption embedding instead of from any other class (0: Reed et al.'s
            uniform draw). With uniform draws most mismatches differ in kind, which the
            discriminator tells from the picture alone, and few teach it the words that
            separate a rotten apple from a fresh one.
        shape_from: The factorised generator's shape stage: a trained ``sentence+colour``
            TI-GAN export (:mod:`perception.gan_factorised_training`).
        standing_batches: Each export's BatchNorm statistics are averaged over this many
            batches of 64 (:func:`recalibrate_batchnorm`).
    """

    spec: GanSpec = field(default_factory=GanSpec)
    steps: int = 3000
    batch: int = 32
    lr: float = 2e-4
    lr_d: float | None = None
    beta1: float = 0.5
    augment_text: bool = True
    mode_seeking: float = 1.0
    seed: int = 0
    gan_int: bool = True
    kl_weight: float = 0.1
    bf16: bool = True
    channels_last: bool = True
    sample_every: int = 250
    checkpoint_every: int = 250
    aux_weight: float = 1.0
    augment_translation: float = 0.0
    augment_cutout: float = 0.0
    keep_exports: bool = False
    ema_decay: float = 0.999
    hard_negatives: float = 0.5
    shape_from: Path | None = None
    standing_batches: int = 16

    def aux_classes(self, data: CaptionedImages) -> int:
        """Size of the discriminator's class head for this data (0: no head)."""
        use = self.aux_weight > 0 and self.spec.model == "tigan"
        return len(data.class_names) if use else 0


StepReport = Callable[[int, int, dict[str, float]], None]


class MismatchSampler:
    """Draws the mismatched captions of the matching-aware loss (and, alike, the matched ones).

    A mismatch is a caption of an image of another class, any of its captions (with only the
    first, the discriminator would judge the other phrasings by the picture alone, and the
    generator would learn them from the class loss only). With probability ``hard_share`` the
    other image comes from one of the ``hard_classes`` classes whose mean caption embedding
    is nearest; otherwise from any other class.

    Args:
        labels: (N,) class index of each image.
        embeddings: (N, K, D) caption embeddings, captions repeated up to K.
        counts: (N,) captions per image.
        hard_share: Share of hard mismatches, in [0, 1].
        hard_classes: How many nearest classes make the hard pool.
    """

    def __init__(self, labels: np.ndarray, embeddings: torch.Tensor, counts: torch.Tensor,
                 hard_share: float, hard_classes: int = 2) -> None:
        if not 0 <= hard_share <= 1:
            raise ValueError(f"hard negatives share {hard_share} must be in [0, 1]")
        self.embeddings, self.counts, self.hard_share = embeddings, counts.numpy(), hard_share
        self.labels = labels
        n_classes = int(labels.max()) + 1
        per_image = torch.stack([embeddings[i, :c].mean(0) for i, c in enumerate(counts)])
        means = torch.stack([per_image[torch.from_numpy(labels == k)].mean(0)
                             for k in range(n_classes)])
        means = F.normalize(means, dim=1)
        similar = means @ means.T
        similar.fill_diagonal_(-float("inf"))
        self.nearest = [similar[k].argsort(descending=True)[:hard_classes].tolist()
                        for k in range(n_classes)]
        self.others = [np.flatnonzero(labels != k) for k in range(n_classes)]
        self.hard = [np.flatnonzero(np.isin(labels, near)) for near in self.nearest]

    def captions(self, idx: np.ndarray, rng: np.random.Generator) -> torch.Tensor:
        """(B, D) one of its captions' embeddings, drawn alike, for each image in ``idx``."""
        pick = rng.integers(0, 1 << 30, size=len(idx)) % self.counts[idx]
        return self.embeddings[idx, pick]

    def draw(self, idx: np.ndarray, rng: np.random.Generator) -> torch.Tensor:
        """(B, D) one mismatched caption embedding for each image index in ``idx``."""
        chosen = np.empty(len(idx), dtype=np.int64)
        for b, i in enumerate(idx):
            k = self.labels[i]
            pool = self.hard[k] if rng.random() < self.hard_share else self.others[k]
            chosen[b] = pool[rng.integers(len(pool))]
        return self.captions(chosen, rng)


def diff_augment(images: torch.Tensor, translation: float, cutout: float) -> torch.Tensor:
    """Differentiable augmentation of what the discriminator sees (DiffAugment).

    Zhao et al., NeurIPS 2020: a random shift of up to ``translation`` of the side (zero
    fill) and a zeroed square of ``cutout`` of the side, per image. Applied alike to real
    and generated images in both updates, it keeps a discriminator from memorising a small
    data set without teaching the generator to draw shifted or holed pictures. No colour
    changes: colour is what the text describes.
    """
    if translation <= 0 and cutout <= 0:
        return images
    b, _, h, w = images.shape
    out = images
    if translation > 0:
        shift = torch.randint(-int(translation * w), int(translation * w) + 1, (b, 2))
        theta = torch.zeros(b, 2, 3)
        theta[:, 0, 0] = theta[:, 1, 1] = 1.0
        theta[:, :, 2] = shift.float() * 2.0 / torch.tensor([w, h])
        grid = F.affine_grid(theta, list(images.shape), align_corners=False)
        out = F.grid_sample(out.float(), grid.to(out.device), mode="nearest",
                            padding_mode="zeros", align_corners=False).to(images.dtype)
    if cutout > 0:
        size = max(1, int(cutout * w))
        cx = torch.randint(0, w, (b, 1, 1))
        cy = torch.randint(0, h, (b, 1, 1))
        xs = torch.arange(w).view(1, 1, w)
        ys = torch.arange(h).view(1, h, 1)
        hole = ((xs - cx).abs() <= size // 2) & ((ys - cy).abs() <= size // 2)
        out = out * (~hole).unsqueeze(1).to(out.dtype)
    return out.contiguous(memory_format=torch.channels_last) if images.is_contiguous(
        memory_format=torch.channels_last) else out


def _state_tensors(prefix: str, optimiser: torch.optim.Optimizer) -> tuple[dict, dict]:
    state = optimiser.state_dict()
    # channels_last parameters give channels_last Adam moments: store them contiguous.
    tensors = {f"{prefix}.{i}.{k}": v.contiguous() for i, s in state["state"].items()
               for k, v in s.items() if isinstance(v, torch.Tensor)}
    return tensors, {"param_groups": state["param_groups"]}


def _load_optimiser(optimiser: torch.optim.Optimizer, prefix: str, tensors: dict,
                    meta: dict) -> None:
    state: dict[int, dict[str, torch.Tensor]] = {}
    for key, value in tensors.items():
        if key.startswith(prefix + "."):
            _, i, k = key.split(".", 2)
            state.setdefault(int(i), {})[k] = value
    optimiser.load_state_dict({"state": state, "param_groups": meta["param_groups"]})


def update_average(average: torch.nn.Module, model: torch.nn.Module, decay: float) -> None:
    """``average <- decay * average + (1 - decay) * model``, parameters and float buffers."""
    with torch.no_grad():
        for a, m in zip(average.parameters(), model.parameters(), strict=True):
            a.lerp_(m, 1.0 - decay)
        for buf, src in zip(average.buffers(), model.buffers(), strict=True):
            if buf.is_floating_point():
                buf.lerp_(src, 1.0 - decay)
            else:
                buf.copy_(src)


def save_training_state(path: Path, generator: torch.nn.Module, discriminator: torch.nn.Module,
                        opt_g: torch.optim.Optimizer, opt_d: torch.optim.Optimizer,
                        info: dict[str, Any], average: torch.nn.Module | None = None) -> None:
    """Both networks, optimisers and the generator's average, for resuming.

    Written to a temporary file, then renamed, so that a crash never leaves half a state.
    """
    tensors = {f"generator.{k}": v.contiguous() for k, v in generator.state_dict().items()}
    if average is not None:
        tensors |= {f"average.{k}": v.contiguous() for k, v in average.state_dict().items()}
    tensors |= {f"discriminator.{k}": v.contiguous()
                for k, v in discriminator.state_dict().items()}
    tg, mg = _state_tensors("opt_g", opt_g)
    td, md = _state_tensors("opt_d", opt_d)
    meta = {"format": FORMAT + "/state", "info": json.dumps({**info, "opt_g": mg, "opt_d": md})}
    tmp = path.with_name(path.name + ".tmp")
    save_file({**tensors, **tg, **td}, str(tmp), metadata=meta)
    tmp.replace(path)


def export_generator(path: Path, generator: torch.nn.Module, info: dict[str, Any]) -> Path:
    """The generator alone as safetensors, plus ``path.with_suffix('.json')`` describing it."""
    meta = {"format": FORMAT, "info": json.dumps(info)}
    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.contiguous() for k, v in generator.state_dict().items()}, str(tmp),
              metadata=meta)
    tmp.replace(path)
    sidecar = path.with_suffix(".json")
    sidecar.write_text(json.dumps(info, indent=2) + "\n")
    return sidecar


def read_checkpoint_info(path: Path) -> dict[str, Any]:
    """The JSON info inside a checkpoint (raises CheckpointError on anything wrong)."""
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
    except (SafetensorError, OSError, ValueError) as e:
        raise CheckpointError(f"{path}: not a readable safetensors checkpoint ({e})") from e
    if not str(meta.get("format", "")).startswith(FORMAT):
        raise CheckpointError(f"{path}: not a robot-can-imagine GAN checkpoint "
                              f"(format {meta.get('format')!r})")
    try:
        info = json.loads(meta["info"])
    except (KeyError, json.JSONDecodeError) as e:
        raise CheckpointError(f"{path}: its metadata is damaged ({e})") from e
    return dict(info)


def load_generator(path: Path, expect: GanSpec | None = None) -> tuple[torch.nn.Module, dict]:
    """Build the generator a checkpoint describes and load its weights (no pickle).

    Args:
        path: An exported generator (or a training state).
        expect: If given, the checkpoint must be of exactly this architecture and width.

    Raises:
        CheckpointError: Missing, corrupt, or not the expected architecture/width.
    """
    info = read_checkpoint_info(path)
    try:
        spec = GanSpec(**info["spec"])
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: its spec is missing or invalid ({e})") from e
    if expect is not None and spec != expect:
        raise CheckpointError(f"{path}: is a {spec.model} of width {spec.width}, expected a "
                              f"{expect.model} of width {expect.width}")
    generator = build_generator(spec)
    try:
        tensors = load_file(str(path))
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"{path}: cannot read its tensors ({e})") from e
    # A training state: its moving average is what an export of it would hold.
    for prefix in ("average.", "generator."):
        if any(k.startswith(prefix) for k in tensors):
            tensors = {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}
            break
    try:
        generator.load_state_dict(tensors, strict=True)
    except RuntimeError as e:
        first = str(e).splitlines()[0]
        raise CheckpointError(f"{path}: weights do not fit a {spec.model} of width "
                              f"{spec.width}: {first}") from e
    generator.eval()
    return generator, info


def _embed_all(data: CaptionedImages, code: str = "sentence"
               ) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, K, D) caption codes (captions repeated up to K) and (N,) caption counts."""
    from perception.text_encoder import shared_encoder, text_codes

    k = max(len(c) for c in data.captions)
    flat = [c for caps in data.captions for c in caps]
    vectors = text_codes(shared_encoder(), flat, code)
    out = np.zeros((len(data.captions), k, vectors.shape[1]), dtype=np.float32)
    pos = 0
    counts = []
    for i, caps in enumerate(data.captions):
        n = len(caps)
        out[i] = vectors[pos + np.arange(k) % n]
        counts.append(n)
        pos += n
    return torch.from_numpy(out), torch.tensor(counts)


def recalibrate_batchnorm(generator: torch.nn.Module, texts: torch.Tensor, batches: int = 16,
                          batch: int = 64, seed: int = 0) -> None:
    """Re-estimate BatchNorm running statistics with the finished weights ("standing stats").

    During training the statistics trail weights that keep changing, so inference in eval
    mode drifts far from what the network does in training. Averaging fresh statistics over
    many batches fixes that.
    """
    gen = torch.Generator().manual_seed(seed)
    norms = [m for m in generator.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # a cumulative average
    was_training = generator.training
    generator.train()
    with torch.no_grad():
        for _ in range(batches):
            pick = torch.randint(0, len(texts), (batch,), generator=gen)
            noise = torch.randn(batch, spec_of(generator).noise_dim, generator=gen)
            generator(noise, texts[pick], sample_ca=True)
    for m, momentum in zip(norms, saved, strict=True):
        m.momentum = momentum
    generator.train(was_training)


def sample_grid(generator: torch.nn.Module, texts: torch.Tensor, per_text: int, seed: int
                ) -> np.ndarray:
    """Rows of images, one row per text embedding: (rows*64, per_text*64, 3) uint8."""
    gen = torch.Generator().manual_seed(seed)
    rows = []
    with torch.inference_mode():
        was_training = generator.training
        generator.eval()
        for t in texts:
            noise = torch.randn(per_text, spec_of(generator).noise_dim, generator=gen)
            images, _, _ = generator(noise, t.expand(per_text, -1), sample_ca=False)
            rows.append(torch.cat(list(images), dim=2))
        generator.train(was_training)
    grid = torch.cat(rows, dim=1)
    return ((grid.permute(1, 2, 0).float().clamp(-1, 1) + 1) * 127.5).round().byte().numpy()


@dataclass
class _Networks:
    """The networks being trained, their optimisers and the exported moving average."""

    generator: torch.nn.Module
    discriminator: torch.nn.Module
    opt_g: torch.optim.Optimizer
    opt_d: torch.optim.Optimizer
    average: torch.nn.Module | None
    aux_classes: int

    def score(self, image: torch.Tensor, text: torch.Tensor
              ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The discriminator's logit and, with a class head, its class logits."""
        if self.aux_classes:
            return self.discriminator.score(image, text)  # type: ignore[operator]
        return self.discriminator(image, text), None


@dataclass
class _Feed:
    """The training set as the steps draw from it, and where its samples go."""

    embeddings: torch.Tensor
    labels: np.ndarray
    mismatches: MismatchSampler
    images: torch.Tensor
    grid_texts: torch.Tensor
    samples_dir: Path
    batch: int
    ones: torch.Tensor
    zeros: torch.Tensor


@dataclass
class _Run:
    """One training: settings, networks, data, random draws and the clock."""

    config: TrainConfig
    data: CaptionedImages
    out: Path
    nets: _Networks
    feed: _Feed
    rng: np.random.Generator
    start_step: int
    elapsed: float
    losses: dict[str, float] = field(default_factory=dict)

    @property
    def state_path(self) -> Path:
        """Where the training state goes, beside the exported generator."""
        return self.out.with_name(self.out.stem + ".state.safetensors")


@dataclass
class _Batch:
    """One step's draw: matched and mismatched captions, real pictures, noise, classes."""

    right: torch.Tensor
    wrong: torch.Tensor
    real: torch.Tensor
    noise: torch.Tensor
    target: torch.Tensor


@dataclass
class _Judged:
    """One step's generated pictures and the discriminator's update on them."""

    fake: torch.Tensor
    mu: torch.Tensor
    logvar: torch.Tensor
    d_loss: torch.Tensor
    d_real: torch.Tensor
    d_fake: torch.Tensor


def train(data: CaptionedImages, out: Path, config: TrainConfig,
          resume: Path | None = None, report: StepReport | None = None) -> dict[str, Any]:
    """Train and export a generator to ``out`` (+ sidecar), with states and samples beside it.

    Args:
        data: The captioned images.
        out: The exported generator's path (``.safetensors``).
        config: Settings.
        resume: A training state to continue from (its spec must match).
        report: Called after each step with (step, steps, losses).

    Returns:
        The info written to the sidecar.

    Raises:
        CheckpointError: If ``resume`` is unusable.
    """
    if config.spec.model == "factorised":
        from perception.gan_factorised_training import train_factorised

        return train_factorised(data, out, config, resume, report)
    run = _setup(data, out, config, resume)
    t_last = time.perf_counter()
    for step in range(run.start_step + 1, config.steps + 1):
        judged, g_loss, g_aux = _train_step(run, step)
        now = time.perf_counter()
        run.elapsed += now - t_last
        t_last = now
        run.losses = _losses(judged, g_loss, g_aux)
        if report is not None:
            report(step, config.steps, run.losses)
        _checkpoint(run, step)
    return _info(run, config.steps)


def _setup(data: CaptionedImages, out: Path, config: TrainConfig,
           resume: Path | None) -> _Run:
    """Seed, build (or resume) the networks, and lay out the data and the samples folder."""
    torch.manual_seed(config.seed)
    aux_classes = config.aux_classes(data)
    generator, discriminator = build(config.spec, aux_classes)
    opt_g = torch.optim.Adam(generator.parameters(), config.lr, betas=(config.beta1, 0.999))
    opt_d = torch.optim.Adam(discriminator.parameters(), config.lr_d or config.lr,
                             betas=(config.beta1, 0.999))
    rng, start_step, elapsed, saved_average = _start(config, resume, generator, discriminator,
                                                     opt_g, opt_d)
    if config.channels_last:
        generator = generator.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        discriminator = discriminator.to(  # type: ignore[call-overload]
            memory_format=torch.channels_last)
    nets = _Networks(generator, discriminator, opt_g, opt_d,
                     moving_average(generator, config, saved_average), aux_classes)
    return _Run(config, data, out, nets, _feed(data, out, config), rng, start_step, elapsed)


def _start(config: TrainConfig, resume: Path | None, generator: torch.nn.Module,
           discriminator: torch.nn.Module, opt_g: torch.optim.Optimizer,
           opt_d: torch.optim.Optimizer
           ) -> tuple[np.random.Generator, int, float, dict[str, torch.Tensor]]:
    """Seed a fresh training, or resume one into the networks and optimisers.

    Returns:
        (the random generator, steps done, training seconds so far, the saved moving
        average's tensors; empty when starting afresh).
    """
    if resume is None:
        return np.random.default_rng(config.seed), 0, 0.0, {}
    start_step, elapsed, saved_average = _resume(resume, config, generator, discriminator,
                                                 opt_g, opt_d)
    torch.manual_seed(config.seed + start_step)
    return np.random.default_rng([config.seed, start_step]), start_step, elapsed, saved_average


def moving_average(generator: torch.nn.Module, config: TrainConfig,
                   saved: dict[str, torch.Tensor]) -> torch.nn.Module | None:
    """The exported generator: a moving average of the trained weights, or None (the weights).

    It carries on from ``saved`` when a resumed training had one.
    """
    average = copy.deepcopy(generator) if config.ema_decay > 0 else None
    if average is not None and saved:
        average.load_state_dict(saved)
    return average


def _resume(resume: Path, config: TrainConfig, generator: torch.nn.Module,
            discriminator: torch.nn.Module, opt_g: torch.optim.Optimizer,
            opt_d: torch.optim.Optimizer) -> tuple[int, float, dict[str, torch.Tensor]]:
    """Load a training state into the networks and optimisers.

    Returns:
        (steps done, training seconds so far, the saved moving average's tensors).
    """
    info = read_checkpoint_info(resume)
    if GanSpec(**info["spec"]) != config.spec:
        raise CheckpointError(f"{resume}: was trained as {info['spec']}, not "
                              f"{asdict(config.spec)}")
    tensors = load_file(str(resume))
    generator.load_state_dict({k[10:]: v for k, v in tensors.items()
                               if k.startswith("generator.")})
    discriminator.load_state_dict({k[14:]: v for k, v in tensors.items()
                                   if k.startswith("discriminator.")})
    _load_optimiser(opt_g, "opt_g", tensors, info["opt_g"])
    _load_optimiser(opt_d, "opt_d", tensors, info["opt_d"])
    saved_average = {k[8:]: v for k, v in tensors.items() if k.startswith("average.")}
    return int(info["steps"]), float(info.get("train_seconds", 0.0)), saved_average


def _feed(data: CaptionedImages, out: Path, config: TrainConfig) -> _Feed:
    """Caption codes, labels and pictures as tensors; makes the output and samples folders."""
    embeddings, counts = _embed_all(data, config.spec.text_code)
    class_index = {name: i for i, name in enumerate(data.class_names)}
    labels = np.array([class_index[c] for c in data.classes])
    mismatches = MismatchSampler(labels, embeddings, counts, config.hard_negatives)
    images = data.images.float().div(127.5).sub(1.0)
    # One fixed caption per class for the sample grids.
    firsts = [int(np.flatnonzero(labels == i)[0]) for i in range(len(class_index))]
    grid_texts = embeddings[firsts, 0]
    out.parent.mkdir(parents=True, exist_ok=True)
    samples_dir = out.with_name(out.stem + "_samples")
    samples_dir.mkdir(exist_ok=True)
    batch = min(config.batch, len(images))
    return _Feed(embeddings, labels, mismatches, images, grid_texts, samples_dir, batch,
                 torch.ones(batch), torch.zeros(batch))


def _info(run: _Run, step: int) -> dict[str, Any]:
    """The sidecar's and the training state's description of the training at ``step``."""
    config, data, elapsed = run.config, run.data, run.elapsed
    return {"spec": asdict(config.spec), "steps": step, "batch": run.feed.batch,
            "dataset": str(data.source), "images": len(run.feed.images),
            "classes": data.class_names,
            "seed": config.seed, "train_seconds": round(elapsed, 1),
            "train_minutes": round(elapsed / 60, 2), "bf16": config.bf16,
            "gan_int": config.gan_int, "augment_text": config.augment_text,
            "kl_weight": config.kl_weight, "mode_seeking": config.mode_seeking,
            "lr": config.lr, "lr_d": config.lr_d or config.lr, "beta1": config.beta1,
            "aux_weight": config.aux_weight if run.nets.aux_classes else 0.0,
            "augment_translation": config.augment_translation,
            "augment_cutout": config.augment_cutout, "ema_decay": config.ema_decay,
            "hard_negatives": config.hard_negatives, "mismatch": "any caption",
            "losses": run.losses}


def _train_step(run: _Run, step: int
                ) -> tuple[_Judged, torch.Tensor, torch.Tensor | None]:
    """One discriminator and one generator update, then the moving average's.

    Returns:
        The discriminator's pass, the generator's adversarial loss and its class loss (None
        without a class head).
    """
    batch = _draw_batch(run)
    judged = _update_discriminator(run, batch)
    g_loss, g_aux = _update_generator(run, batch, judged)
    average = run.nets.average
    if average is not None:
        decay = min(run.config.ema_decay, (1 + step) / (10 + step))
        update_average(average, run.nets.generator, decay)
    return judged, g_loss, g_aux


def _draw_batch(run: _Run) -> _Batch:
    """Draw a step's images, their captions and mismatches, and the generator's noise."""
    feed = run.feed
    idx = run.rng.choice(len(feed.images), size=feed.batch, replace=False)
    right = feed.mismatches.captions(idx, run.rng)
    wrong = feed.mismatches.draw(idx, run.rng)
    real = feed.images[idx]
    if run.config.channels_last:
        real = real.contiguous(memory_format=torch.channels_last)
    noise = torch.randn(feed.batch, run.config.spec.noise_dim)
    target = torch.from_numpy(feed.labels[idx])
    return _Batch(right, wrong, real, noise, target)


def _update_discriminator(run: _Run, b: _Batch) -> _Judged:
    """Generate the step's pictures and update the discriminator on them and the real ones."""
    config, nets = run.config, run.nets
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        # One generator pass serves both updates: the discriminator sees it detached.
        fake, mu, logvar = nets.generator(b.noise, b.right, sample_ca=config.augment_text)
        real_seen = diff_augment(b.real, config.augment_translation, config.augment_cutout)
        d_real, c_real = nets.score(real_seen, b.right)
        d_wrong, c_wrong = nets.score(real_seen, b.wrong)
        d_fake = nets.discriminator(diff_augment(fake.detach(), config.augment_translation,
                                                 config.augment_cutout), b.right)
    d_real, d_wrong, d_fake = d_real.float(), d_wrong.float(), d_fake.float()
    ones, zeros = run.feed.ones, run.feed.zeros
    d_loss = F.binary_cross_entropy_with_logits(d_real, ones * 0.9) + 0.5 * (
        F.binary_cross_entropy_with_logits(d_wrong, zeros)
        + F.binary_cross_entropy_with_logits(d_fake, zeros))
    if c_real is not None and c_wrong is not None:
        d_loss = d_loss + config.aux_weight * 0.5 * (
            F.cross_entropy(c_real.float(), b.target) + F.cross_entropy(c_wrong.float(), b.target))
    nets.opt_d.zero_grad(set_to_none=True)
    d_loss.backward()
    nets.opt_d.step()
    return _Judged(fake, mu, logvar, d_loss, d_real, d_fake)


def _update_generator(run: _Run, b: _Batch, judged: _Judged
                      ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Update the generator; returns its adversarial loss and its class loss (or None)."""
    config, nets = run.config, run.nets
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        g_logit, c_fake = nets.score(diff_augment(judged.fake, config.augment_translation,
                                                  config.augment_cutout), b.right)
        g_loss = F.binary_cross_entropy_with_logits(g_logit.float(), run.feed.ones)
        if config.gan_int:
            g_loss = g_loss + _interpolation_loss(run, b.right)
    g_total = g_loss + config.kl_weight * kl_loss(judged.mu.float(), judged.logvar.float())
    g_aux = None
    if c_fake is not None:
        g_aux = F.cross_entropy(c_fake.float(), b.target)
        g_total = g_total + config.aux_weight * g_aux
    if config.mode_seeking > 0:
        g_total = g_total + _mode_seeking_loss(run, b, judged.fake)
    nets.opt_g.zero_grad(set_to_none=True)
    g_total.backward()
    nets.opt_g.step()
    return g_loss, g_aux


def _interpolation_loss(run: _Run, right: torch.Tensor) -> torch.Tensor:
    """GAN-INT: the generator's loss on pictures of halfway mixes with other captions."""
    config, feed, nets = run.config, run.feed, run.nets
    other = feed.mismatches.captions(run.rng.choice(len(feed.images), size=feed.batch), run.rng)
    mixed = 0.5 * right + 0.5 * other
    fake_int, _, _ = nets.generator(torch.randn(feed.batch, config.spec.noise_dim), mixed,
                                    sample_ca=config.augment_text)
    return F.binary_cross_entropy_with_logits(
        nets.discriminator(diff_augment(fake_int, config.augment_translation,
                                        config.augment_cutout), mixed).float(), feed.ones)


def _mode_seeking_loss(run: _Run, b: _Batch, fake: torch.Tensor) -> torch.Tensor:
    """MSGAN's term: small when a second noise gives a different picture for the caption."""
    config = run.config
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        noise2 = torch.randn(run.feed.batch, config.spec.noise_dim)
        fake2, _, _ = run.nets.generator(noise2, b.right, sample_ca=config.augment_text)
    ratio = (fake.float() - fake2.float()).abs().mean(dim=(1, 2, 3)) / (
        b.noise - noise2).abs().mean(dim=1)
    return config.mode_seeking / (ratio.mean() + 1e-5)


def _losses(judged: _Judged, g_loss: torch.Tensor, g_aux: torch.Tensor | None
            ) -> dict[str, float]:
    """The step's losses as reported (rounded)."""
    losses = {"d": round(judged.d_loss.item(), 4), "g": round(g_loss.item(), 4),
              "d_real": round(torch.sigmoid(judged.d_real).mean().item(), 3),
              "d_fake": round(torch.sigmoid(judged.d_fake).mean().item(), 3)}
    if g_aux is not None:
        losses["g_class"] = round(g_aux.item(), 4)
    return losses


def _checkpoint(run: _Run, step: int) -> None:
    """Save the training state, and sample and export, when ``step`` is due for them."""
    config, nets = run.config, run.nets
    if step % config.checkpoint_every == 0 or step == config.steps:
        save_training_state(run.state_path, nets.generator, nets.discriminator, nets.opt_g,
                            nets.opt_d, _info(run, step), nets.average)
    if step % config.sample_every == 0 or step == config.steps:
        _sample_and_export(run, step)


def _sample_and_export(run: _Run, step: int) -> None:
    """Write the step's sample grid and export the generator (and keep a copy if asked)."""
    config, nets, samples_dir = run.config, run.nets, run.feed.samples_dir
    # Sample and export from a copy with standing BatchNorm statistics; training
    # goes on with the running ones.
    frozen = copy.deepcopy(nets.average if nets.average is not None else nets.generator)
    recalibrate_batchnorm(frozen, run.feed.embeddings.flatten(0, 1), config.standing_batches,
                          seed=config.seed)
    grid = sample_grid(frozen, run.feed.grid_texts, 8, config.seed)
    Image.fromarray(grid).save(samples_dir / f"step{step:06d}.png")
    export_generator(run.out, frozen, _info(run, step))
    if config.keep_exports:
        export_generator(samples_dir / f"generator_step{step:06d}.safetensors", frozen,
                         _info(run, step))
