"""Training end to end on a tiny captioned folder: export, sidecar, samples, resume."""

import dataclasses
import json

import numpy as np
import pytest
from PIL import Image

from perception.errors import CheckpointError, DatasetError
from perception.gan_models import GanSpec
from perception.gan_training import (
    TrainConfig,
    load_captioned_images,
    load_generator,
    read_checkpoint_info,
    train,
)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    folder = tmp_path_factory.mktemp("captioned")
    (folder / "images").mkdir()
    rows = []
    for i in range(8):
        colour = (200, 30, 30) if i % 2 else (30, 200, 30)
        pixels = np.full((64, 64, 3), 90, np.uint8)
        pixels[16:48, 16:48] = colour
        Image.fromarray(pixels).save(folder / "images" / f"{i}.png")
        name = "red apple" if i % 2 else "green apple"
        rows.append({"path": f"images/{i}.png", "captions": [f"a {name}", f"one {name}"],
                     "class": name})
    (folder / "captions.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return load_captioned_images(folder)


def _config(steps):
    return TrainConfig(spec=GanSpec("tigan", width=0.0625), steps=steps, batch=4,
                       sample_every=2, checkpoint_every=2)


def test_training_exports_a_loadable_generator_with_its_story(tiny_data, tmp_path):
    out = tmp_path / "g.safetensors"
    seen = []
    config = dataclasses.replace(_config(2), keep_exports=True)
    info = train(tiny_data, out, config, report=lambda s, n, losses: seen.append(losses))
    assert len(seen) == 2 and "g_class" in seen[-1]  # the auxiliary class loss is trained
    assert info["steps"] == 2 and info["aux_weight"] == 1.0
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert sidecar["classes"] == ["green apple", "red apple"] and sidecar["seed"] == 0
    generator, loaded_info = load_generator(out, expect=GanSpec("tigan", width=0.0625))
    assert loaded_info["steps"] == 2 and not generator.training
    assert (tmp_path / "g_samples" / "step000002.png").is_file()
    kept, _ = load_generator(tmp_path / "g_samples" / "generator_step000002.safetensors")
    assert not kept.training
    state = tmp_path / "g.state.safetensors"
    assert read_checkpoint_info(state)["steps"] == 2


def test_training_resumes_where_it_stopped(tiny_data, tmp_path):
    out = tmp_path / "g.safetensors"
    train(tiny_data, out, _config(2))
    steps = []
    info = train(tiny_data, out, _config(3), resume=tmp_path / "g.state.safetensors",
                 report=lambda s, n, losses: steps.append(s))
    assert steps == [3] and info["steps"] == 3
    other = TrainConfig(spec=GanSpec("tigan", width=0.125), steps=4)
    with pytest.raises(CheckpointError, match="was trained as"):
        train(tiny_data, tmp_path / "h.safetensors", other,
              resume=tmp_path / "g.state.safetensors")


def test_a_folder_without_captions_says_how_to_make_one(tmp_path):
    with pytest.raises(DatasetError, match="imagine dataset --out"):
        load_captioned_images(tmp_path)


def test_diff_augment_shifts_and_cuts_but_keeps_colours_and_gradients():
    import torch

    from perception.gan_training import diff_augment

    torch.manual_seed(0)
    images = torch.rand(6, 3, 64, 64, requires_grad=True)
    out = diff_augment(images, 0.125, 0.5)
    assert out.shape == images.shape
    # Every pixel is either an input pixel (shifted) or zero: no colour is invented.
    values = set(images.detach().flatten().tolist()) | {0.0}
    assert set(out.detach().flatten()[:500].tolist()) <= values
    assert (out == 0).float().mean() > 0.1  # the cut-out and the shift's fill
    out.sum().backward()
    assert images.grad is not None and images.grad.abs().sum() > 0
    assert diff_augment(images, 0.0, 0.0) is images
