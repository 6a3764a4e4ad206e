"""Training of the factorised generator (:class:`perception.gan_models.FactorisedGenerator`).

Each stage learns from what the renderer knows of every training picture:

- the **shape stage** adversarially, against the real pictures' (mask, shading) pairs
  (:func:`perception.gan_models.shape_picture`), with the TI-GAN discriminator's
  matching-aware loss on the description's kind words (real with the right words -> 1, real
  with another kind-and-freshness class's words -> 0, generated -> 0) and its class head on
  the kind-and-freshness classes (TAC-GAN), plus MSGAN's mode-seeking term;
- the **background stage** adversarially, against the real pictures with their fruit
  inpainted away;
- the **appearance stage** by rebuilding each real picture's object from its own shading,
  its mask and its caption's colour words (L1 on the object's pixels), so that colour words
  are learned as what they do to any shading, whatever the kind.

Training states, exports, samples and resuming are those of :mod:`perception.gan_training`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from perception.errors import DatasetError
from perception.gan_models import (
    FactorisedCritics,
    FactorisedGenerator,
    Stages,
    build,
    kl_loss,
    luminance,
    shape_picture,
)
from perception.gan_training import (
    CaptionedImages,
    MismatchSampler,
    StepReport,
    TrainConfig,
    _checkpoint,
    _embed_all,
    _Feed,
    _info,
    _Networks,
    _Run,
    _start,
    moving_average,
    update_average,
)

APPEARANCE_LR_FACTOR = 5.0
"""The appearance stage's learning rate over the others' (its loss is a plain regression)."""


def shape_class(name: str) -> str:
    """The kind-and-freshness class of a training class ("green apple" -> "fresh apple")."""
    return ("rotten " if name.startswith("rotten") else "fresh ") + name.split()[-1]


def inpainted_backgrounds(images: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """The pictures with their object painted over from its surroundings (Telea), in [-1, 1].

    Args:
        images: (N, 3, H, W) uint8.
        masks: (N, 1, H, W) uint8, 255 on the object.
    """
    kernel = np.ones((5, 5), np.uint8)
    out = np.empty((len(images), images.shape[2], images.shape[3], 3), dtype=np.uint8)
    for i, (image, mask) in enumerate(zip(images.permute(0, 2, 3, 1).numpy(),
                                          masks[:, 0].numpy(), strict=True)):
        hole = cv2.dilate((mask > 0).astype(np.uint8) * 255, kernel)
        out[i] = cv2.inpaint(np.ascontiguousarray(image), hole, 5, cv2.INPAINT_TELEA)
    return torch.from_numpy(out).permute(0, 3, 1, 2).float().div(127.5).sub(1.0).contiguous()


@dataclass
class _FactorisedFeed(_Feed):
    """The feed, with what the stages learn from besides the pictures."""

    masks: torch.Tensor  # (N, 1, H, W) in [0, 1]
    backgrounds: torch.Tensor  # (N, 3, H, W) in [-1, 1]


@dataclass
class _Draw:
    """One step's draw."""

    right: torch.Tensor
    wrong: torch.Tensor
    real: torch.Tensor
    mask: torch.Tensor
    background: torch.Tensor
    noise: torch.Tensor
    target: torch.Tensor


def train_factorised(data: CaptionedImages, out: Path, config: TrainConfig,
                     resume: Path | None = None, report: StepReport | None = None
                     ) -> dict[str, Any]:
    """Train and export a factorised generator (see :func:`perception.gan_training.train`).

    Raises:
        DatasetError: If the data set has no object masks.
        CheckpointError: If ``resume`` is unusable.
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
        _checkpoint(run, step)
    return _info(run, config.steps)


def _setup(data: CaptionedImages, out: Path, config: TrainConfig, resume: Path | None) -> _Run:
    torch.manual_seed(config.seed)
    shapes = [shape_class(c) for c in data.classes]
    names = list(dict.fromkeys(shapes))
    generator, critics = build(config.spec, len(names) if config.aux_weight > 0 else 0)
    assert isinstance(generator, FactorisedGenerator)
    # The appearance stage learns a regression, at a higher rate than the adversarial stages.
    painting = {id(p) for p in generator.appearance.parameters()}
    groups: list[dict[str, Any]] = [
        {"params": [p for p in generator.parameters() if id(p) not in painting]},
        {"params": list(generator.appearance.parameters()),
         "lr": config.lr * APPEARANCE_LR_FACTOR}]
    opt_g = torch.optim.Adam(groups, config.lr, betas=(config.beta1, 0.999))
    opt_d = torch.optim.Adam(critics.parameters(), config.lr_d or config.lr,
                             betas=(config.beta1, 0.999))
    rng, start_step, elapsed, saved_average = _start(config, resume, generator, critics,
                                                     opt_g, opt_d)
    nets = _Networks(generator, critics, opt_g, opt_d,
                     moving_average(generator, config, saved_average), len(names))
    return _Run(config, data, out, nets, _feed(data, out, config, shapes, names), rng,
                start_step, elapsed)


def _feed(data: CaptionedImages, out: Path, config: TrainConfig, shapes: list[str],
          names: list[str]) -> _FactorisedFeed:
    assert data.masks is not None
    embeddings, counts = _embed_all(data, config.spec.text_code)
    labels = np.array([names.index(s) for s in shapes])
    mismatches = MismatchSampler(labels, embeddings, counts, config.hard_negatives)
    # One fixed caption per training class for the sample grids.
    firsts = [data.classes.index(name) for name in data.class_names]
    out.parent.mkdir(parents=True, exist_ok=True)
    samples_dir = out.with_name(out.stem + "_samples")
    samples_dir.mkdir(exist_ok=True)
    batch = min(config.batch, len(data.images))
    return _FactorisedFeed(
        embeddings, labels, mismatches, data.images.float().div(127.5).sub(1.0),
        embeddings[firsts, 0], samples_dir, batch, torch.ones(batch), torch.zeros(batch),
        data.masks.float().div(255.0), inpainted_backgrounds(data.images, data.masks))


def _draw(run: _Run) -> _Draw:
    feed = run.feed
    assert isinstance(feed, _FactorisedFeed)
    idx = run.rng.choice(len(feed.images), size=feed.batch, replace=False)
    return _Draw(feed.mismatches.captions(idx, run.rng), feed.mismatches.draw(idx, run.rng),
                 feed.images[idx], feed.masks[idx], feed.backgrounds[idx],
                 torch.randn(feed.batch, run.config.spec.noise_dim),
                 torch.from_numpy(feed.labels[idx]))


def _networks(run: _Run) -> tuple[FactorisedGenerator, FactorisedCritics]:
    """The run's generator and critics, as the factorised classes they are."""
    generator, critics = run.nets.generator, run.nets.discriminator
    assert isinstance(generator, FactorisedGenerator)
    assert isinstance(critics, FactorisedCritics)
    return generator, critics


def _step(run: _Run, step: int) -> dict[str, float]:
    """One update of the critics and one of the generator, then the moving average's."""
    config, nets, feed = run.config, run.nets, run.feed
    b = _draw(run)
    half = config.spec.text_dim // 2
    kind_right, kind_wrong = b.right[:, :half], b.wrong[:, :half]
    real_shape = shape_picture(b.mask, luminance(b.real))
    generator, critics = _networks(run)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        fake = generator.stages(b.noise, b.right, sample_ca=config.augment_text)
        fake_shape = shape_picture(fake.mask, fake.shading)
        d_real, c_real = critics.shape.score(real_shape, kind_right)
        d_wrong, _ = critics.shape.score(real_shape, kind_wrong)
        d_fake, _ = critics.shape.score(fake_shape.detach(), kind_right)
        bg_real = critics.background(b.background)
        bg_fake = critics.background(fake.background.detach())
    ones, zeros = feed.ones, feed.zeros
    bce = F.binary_cross_entropy_with_logits
    d_loss = (bce(d_real.float(), ones * 0.9)
              + 0.5 * (bce(d_wrong.float(), zeros) + bce(d_fake.float(), zeros))
              + bce(bg_real.float(), ones * 0.9) + bce(bg_fake.float(), zeros))
    if c_real is not None:
        d_loss = d_loss + config.aux_weight * F.cross_entropy(c_real.float(), b.target)
    nets.opt_d.zero_grad(set_to_none=True)
    d_loss.backward()
    nets.opt_d.step()
    losses = _update_generator(run, b, fake, kind_right)
    if nets.average is not None:
        update_average(nets.average, nets.generator,
                       min(config.ema_decay, (1 + step) / (10 + step)))
    return {"d": round(d_loss.item(), 4), **losses,
            "d_real": round(torch.sigmoid(d_real.float()).mean().item(), 3),
            "d_fake": round(torch.sigmoid(d_fake.float()).mean().item(), 3)}


def _update_generator(run: _Run, b: _Draw, fake: Stages, kind_right: torch.Tensor
                      ) -> dict[str, float]:
    """The generator's update: shape and background adversarially, appearance by rebuilding."""
    config, nets, feed = run.config, run.nets, run.feed
    generator, critics = _networks(run)
    bce = F.binary_cross_entropy_with_logits
    z_look = b.noise[:, -generator.noise_split[2]:]
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        g_logit, c_fake = critics.shape.score(shape_picture(fake.mask, fake.shading), kind_right)
        g_bg = critics.background(fake.background)
        rebuilt = generator.paint(b.right, z_look, luminance(b.real), b.mask)
    g_loss = bce(g_logit.float(), feed.ones)
    g_total = g_loss + bce(g_bg.float(), feed.ones)
    g_total = g_total + config.kl_weight * kl_loss(fake.mu.float(), fake.logvar.float())
    rebuild = ((rebuilt.float() - b.real).abs() * b.mask).sum() / (3 * b.mask.sum() + 1e-6)
    g_total = g_total + config.rebuild_weight * rebuild
    out = {"g": round(g_loss.item(), 4), "rebuild": round(rebuild.item(), 4)}
    if c_fake is not None:
        g_aux = F.cross_entropy(c_fake.float(), b.target)
        g_total = g_total + config.aux_weight * g_aux
        out["g_class"] = round(g_aux.item(), 4)
    if config.mode_seeking > 0:
        g_total = g_total + _mode_seeking_loss(run, b, fake, kind_right)
    nets.opt_g.zero_grad(set_to_none=True)
    g_total.backward()
    nets.opt_g.step()
    return out


def _mode_seeking_loss(run: _Run, b: _Draw, fake: Stages, kind_right: torch.Tensor
                       ) -> torch.Tensor:
    """MSGAN's term on the shape stage: a second noise should give another outline."""
    config, (generator, _) = run.config, _networks(run)
    n_shape = generator.noise_split[0]
    noise2 = torch.randn(run.feed.batch, n_shape)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        raw2, _, _ = generator.shape(noise2, kind_right, sample_ca=config.augment_text)
    second = shape_picture(torch.sigmoid(raw2[:, :1].float()), torch.sigmoid(raw2[:, 1:].float()))
    first = shape_picture(fake.mask.float(), fake.shading.float())
    ratio = (first - second).abs().mean(dim=(1, 2, 3)) / (
        b.noise[:, :n_shape] - noise2).abs().mean(dim=1)
    return config.mode_seeking / (ratio.mean() + 1e-5)
