"""Training of the factorised generator (:class:`perception.gan_models.FactorisedGenerator`).

The shape stage is a trained TI-GAN generator (``TrainConfig.shape_from``, a
``sentence+colour`` export), copied in and frozen. The two other stages learn by regression
from what the renderer knows of every training picture:

- the **mask stage** finds the object in the picture (binary cross-entropy and Dice against
  the render's object mask);
- the **appearance stage** rebuilds each picture's object from its own shading, its mask and
  its caption's colour words (L1 on the object's pixels), so that colour words are learned as
  what they do to any shading, whatever the kind.

Training states every ``checkpoint_every`` steps and ``--resume``; sample grids and exports
every ``sample_every``, as for the TI-GAN (:mod:`perception.gan_training`). The exported
sidecar's ``train_minutes`` includes the shape stage's own training.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from safetensors.torch import load_file, save_file

from perception.errors import CheckpointError, DatasetError
from perception.gan_models import FactorisedGenerator, GanSpec, build_generator, luminance, spec_of
from perception.gan_training import (
    FORMAT,
    CaptionedImages,
    StepReport,
    TrainConfig,
    _embed_all,
    _load_optimiser,
    _state_tensors,
    export_generator,
    load_generator,
    read_checkpoint_info,
    sample_grid,
)

STAGE_LR_FACTOR = 5.0
"""The stages' learning rate over ``TrainConfig.lr`` (a GAN's rate; these are regressions)."""


@dataclass
class _Run:
    """One training: settings, the generator, its optimiser, the data and the clock."""

    config: TrainConfig
    data: CaptionedImages
    out: Path
    generator: FactorisedGenerator
    optimiser: torch.optim.Optimizer
    shape_info: dict[str, Any]
    embeddings: torch.Tensor  # (N, K, D) caption codes
    counts: np.ndarray  # (N,) captions per picture
    images: torch.Tensor  # (N, 3, H, W) in [-1, 1]
    masks: torch.Tensor  # (N, 1, H, W) in [0, 1]
    rng: np.random.Generator
    start_step: int = 0
    elapsed: float = 0.0
    losses: dict[str, float] = field(default_factory=dict)

    @property
    def state_path(self) -> Path:
        """Where the training state goes, beside the exported generator."""
        return self.out.with_name(self.out.stem + ".state.safetensors")


def single_colour_captions(captions: list[str], painted: bool = False) -> list[str]:
    """The captions, then each again with each hue of its colour phrase alone.

    "a golden yellow banana" also as "a banana golden" and "a banana yellow": the appearance
    stage meets "golden" on its own, as a person may say it, and not only inside a phrase.
    "-ish" words are not split off: "greenish yellow" is a yellow.
    ``painted``: the picture is of a fruit the data set recoloured or tinged; its captions
    that say no colour ("a crisp orange" of a blue orange, or of a reddish one) are left out,
    so that a plain "orange" is painted in an orange's own colours.
    """
    from perception.command import TONES
    from perception.text_encoder import split_colour

    if painted:
        captions = [c for c in captions if split_colour(c)[1]] or captions
    out = list(captions)
    for caption in captions:
        kind, colour = split_colour(caption)
        # "-ish" words shade the hue after them ("greenish yellow" is a yellow): never alone.
        hues = [w for w in colour.split()
                if w not in TONES and w != "sunny" and not w.endswith("ish")]
        if len(colour.split()) > 1:
            out += [f"{kind} {hue}" for hue in dict.fromkeys(hues)]
    return list(dict.fromkeys(out))


def _painted_images(folder: Path, count: int) -> list[bool]:
    """Which pictures of ``folder`` show a fruit the data set recoloured or tinged.

    From its dataset.json (``recoloured_classes``, ``tinged_classes``) and each line's
    attributes in captions.jsonl; all False where either says nothing.
    """
    try:
        meta = json.loads((folder / "dataset.json").read_text())
        lines = [json.loads(line) for line in (folder / "captions.jsonl").read_text(
            ).splitlines() if line.strip()]
    except (OSError, json.JSONDecodeError):
        return [False] * count
    recoloured = set(meta.get("recoloured_classes", []))
    tinged = set(meta.get("tinged_classes", []))
    out = []
    for row in lines[:count]:
        attrs = row.get("attributes") or {}
        out.append(row.get("class") in recoloured
                   or f"{attrs.get('variant')} {attrs.get('kind')}" in tinged)
    return out + [False] * (count - len(out))


def factorised_spec(shape_from: Path) -> GanSpec:
    """The factorised spec whose shape stage is the TI-GAN export ``shape_from``.

    Raises:
        CheckpointError: If it is unreadable or not a ``sentence+colour`` TI-GAN.
    """
    try:
        return FactorisedGenerator.spec_for(GanSpec(**read_checkpoint_info(shape_from)["spec"]))
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{shape_from}: cannot be the shape stage ({e})") from e


def train_factorised(data: CaptionedImages, out: Path, config: TrainConfig,
                     resume: Path | None = None, report: StepReport | None = None
                     ) -> dict[str, Any]:
    """Train and export a factorised generator (see :func:`perception.gan_training.train`).

    Raises:
        DatasetError: If the data set has no object masks.
        CheckpointError: If the shape stage or ``resume`` is unusable.
    """
    if data.masks is None:
        raise DatasetError(f"{data.source}: the factorised generator needs every picture's "
                           "object mask (masks/ and a \"mask\" in each line of captions.jsonl); "
                           "render the set again with `imagine dataset`")
    run = _setup(data, out, config, resume)
    t_last = time.perf_counter()
    for step in range(run.start_step + 1, config.steps + 1):
        run.losses = _step(run, step)
        now = time.perf_counter()
        run.elapsed += now - t_last
        t_last = now
        if report is not None:
            report(step, config.steps, run.losses)
        if step % config.checkpoint_every == 0 or step == config.steps:
            _save_state(run, step)
        if step % config.sample_every == 0 or step == config.steps:
            _sample_and_export(run, step)
    return _info(run, config.steps)


def _setup(data: CaptionedImages, out: Path, config: TrainConfig, resume: Path | None) -> _Run:
    assert data.masks is not None
    if config.shape_from is None:
        raise CheckpointError("the factorised generator needs a trained TI-GAN as its shape "
                              "stage: give --shape-from FILE.safetensors")
    torch.manual_seed(config.seed)
    shape, shape_info = load_generator(Path(config.shape_from))
    if FactorisedGenerator.spec_for(spec_of(shape)) != config.spec:
        raise CheckpointError(f"{config.shape_from}: its TI-GAN does not fit {config.spec}")
    generator = build_generator(config.spec)
    assert isinstance(generator, FactorisedGenerator)
    generator.shape.load_state_dict(shape.state_dict())
    generator.shape.requires_grad_(False)
    trained = [p for p in generator.parameters() if p.requires_grad]
    optimiser = torch.optim.Adam(trained, config.lr * STAGE_LR_FACTOR)
    painted = _painted_images(data.source, len(data.captions))
    taught = replace(data, captions=[single_colour_captions(c, p)
                                     for c, p in zip(data.captions, painted, strict=True)])
    embeddings, counts = _embed_all(taught, config.spec.text_code)
    run = _Run(config, data, out, generator, optimiser, shape_info, embeddings, counts.numpy(),
               data.images.float().div(127.5).sub(1.0), data.masks.float().div(255.0),
               np.random.default_rng(config.seed))
    if resume is not None:
        _resume(run, resume)
    out.parent.mkdir(parents=True, exist_ok=True)
    _samples_dir(run).mkdir(exist_ok=True)
    return run


def _step(run: _Run, step: int) -> dict[str, float]:
    """One update of the mask and appearance stages on a batch of real pictures."""
    config, generator = run.config, run.generator
    generator.train()
    generator.shape.eval()
    batch = min(config.batch, len(run.images))
    idx = run.rng.choice(len(run.images), size=batch, replace=False)
    pick = (run.rng.random(batch) * run.counts[idx]).astype(int)
    text = run.embeddings[idx, pick]
    real, mask = run.images[idx], run.masks[idx]
    flip = torch.from_numpy(run.rng.random(batch) < 0.5)
    real = torch.where(flip[:, None, None, None], real.flip(3), real)
    mask = torch.where(flip[:, None, None, None], mask.flip(3), mask)
    logits = generator.mask(real)
    found = torch.sigmoid(logits)
    dice = 1 - (2 * (found * mask).sum() + 1) / (found.sum() + mask.sum() + 1)
    mask_loss = F.binary_cross_entropy_with_logits(logits, mask) + dice
    z_look = torch.randn(batch, generator.APPEARANCE_NOISE)
    rebuilt = generator.paint(text, z_look, luminance(real), mask)
    rebuild = ((rebuilt - real).abs() * mask).sum() / (3 * mask.sum() + 1e-6)
    for group in run.optimiser.param_groups:  # cosine decay to a tenth, resumable by step
        group["lr"] = config.lr * STAGE_LR_FACTOR * (
            0.1 + 0.45 * (1 + math.cos(math.pi * step / config.steps)))
    run.optimiser.zero_grad(set_to_none=True)
    (mask_loss + rebuild).backward()
    run.optimiser.step()
    return {"mask": round(mask_loss.item(), 4), "dice": round(dice.item(), 4),
            "rebuild": round(rebuild.item(), 4)}


def _info(run: _Run, step: int) -> dict[str, Any]:
    """The sidecar's and the training state's description of the training at ``step``."""
    config, data = run.config, run.data
    shape_minutes = float(run.shape_info.get("train_minutes", 0.0))
    return {"spec": asdict(config.spec), "steps": step, "batch": min(config.batch,
                                                                     len(run.images)),
            "dataset": str(data.source), "images": len(run.images),
            "classes": data.class_names, "seed": config.seed,
            "shape_from": str(config.shape_from), "shape_train_minutes": shape_minutes,
            "stages_train_minutes": round(run.elapsed / 60, 2),
            "train_seconds": round(run.elapsed + 60 * shape_minutes, 1),
            "train_minutes": round(run.elapsed / 60 + shape_minutes, 2),
            "lr": config.lr * STAGE_LR_FACTOR, "losses": run.losses}


def _samples_dir(run: _Run) -> Path:
    return run.out.with_name(run.out.stem + "_samples")


def _save_state(run: _Run, step: int) -> None:
    """The trained stages and the optimiser, written whole or not at all."""
    tensors = {f"generator.{k}": v.contiguous()
               for k, v in run.generator.state_dict().items()}
    opt_tensors, opt_meta = _state_tensors("opt", run.optimiser)
    meta = {"format": FORMAT + "/state",
            "info": json.dumps({**_info(run, step), "opt": opt_meta})}
    tmp = run.state_path.with_name(run.state_path.name + ".tmp")
    save_file({**tensors, **opt_tensors}, str(tmp), metadata=meta)
    tmp.replace(run.state_path)


def _resume(run: _Run, resume: Path) -> None:
    info = read_checkpoint_info(resume)
    if info.get("spec") != asdict(run.config.spec) or "opt" not in info:
        raise CheckpointError(f"{resume}: is not a state of this factorised training "
                              f"({asdict(run.config.spec)})")
    tensors = load_file(str(resume))
    run.generator.load_state_dict({k[10:]: v for k, v in tensors.items()
                                   if k.startswith("generator.")})
    _load_optimiser(run.optimiser, "opt", tensors, info["opt"])
    run.start_step = int(info["steps"])
    run.elapsed = float(info.get("stages_train_minutes", 0.0)) * 60
    torch.manual_seed(run.config.seed + run.start_step)
    run.rng = np.random.default_rng([run.config.seed, run.start_step])


def _sample_and_export(run: _Run, step: int) -> None:
    """Write the step's sample grid (one caption per class) and export the generator."""
    firsts = [run.data.classes.index(name) for name in run.data.class_names]
    grid = sample_grid(run.generator, run.embeddings[firsts, 0], 8, run.config.seed)
    Image.fromarray(grid).save(_samples_dir(run) / f"step{step:06d}.png")
    export_generator(run.out, run.generator, _info(run, step))
