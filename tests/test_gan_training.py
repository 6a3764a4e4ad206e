"""Training end to end on a tiny captioned folder: export, sidecar, samples, resume."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from PIL import Image

from perception.errors import CheckpointError, DatasetError
from perception.gan_models import GanSpec
from perception.gan_training import (
    MismatchSampler,
    TrainConfig,
    load_captioned_images,
    load_generator,
    read_checkpoint_info,
    train,
    update_average,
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
                       sample_every=2, checkpoint_every=2, standing_batches=1)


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


def test_a_colour_coded_generator_is_trained_on_its_captions_colour_words(tiny_data, tmp_path):
    from perception.text_encoder import text_dim

    spec = GanSpec("tigan", width=0.0625, text_code="sentence+colour",
                   text_dim=text_dim("sentence+colour"))
    out = tmp_path / "c.safetensors"
    train(tiny_data, out, dataclasses.replace(_config(1), spec=spec))
    generator, info = load_generator(out)
    assert info["spec"]["text_code"] == "sentence+colour"
    assert generator.ca.fc.in_features == text_dim("sentence+colour")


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


def test_the_moving_average_moves_each_weight_a_share_towards_the_model():
    average, model = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    with torch.no_grad():
        average.weight.fill_(1.0)
        model.weight.fill_(3.0)
    update_average(average, model, 0.75)
    assert torch.allclose(average.weight, torch.full((2, 3), 1.5))
    update_average(average, model, 0.0)
    assert torch.equal(average.weight, model.weight)


def test_the_export_is_the_average_and_a_resume_carries_it_on(tiny_data, tmp_path):
    from safetensors.torch import load_file

    out = tmp_path / "g.safetensors"
    train(tiny_data, out, _config(2))
    state = load_file(str(tmp_path / "g.state.safetensors"))
    exported = load_file(str(out))
    key = next(k for k in exported if k.endswith("weight"))
    assert torch.equal(exported[key], state[f"average.{key}"])
    assert not torch.equal(exported[key], state[f"generator.{key}"])
    train(tiny_data, out, _config(3), resume=tmp_path / "g.state.safetensors")
    resumed = load_file(str(tmp_path / "g.state.safetensors"))
    # Step 3 moves the average 1 - 4/13 of the way from step 2's average to the weights.
    share = 1 - 4 / 13
    want = state[f"average.{key}"] + share * (resumed[f"generator.{key}"]
                                              - state[f"average.{key}"])
    assert torch.allclose(resumed[f"average.{key}"], want, atol=1e-6)
    plain = dataclasses.replace(_config(2), ema_decay=0.0)
    train(tiny_data, tmp_path / "p.safetensors", plain)
    assert not any(k.startswith("average.")
                   for k in load_file(str(tmp_path / "p.state.safetensors")))


def test_a_folder_without_captions_says_how_to_make_one(tmp_path):
    with pytest.raises(DatasetError, match="imagine dataset --out"):
        load_captioned_images(tmp_path)


def test_diff_augment_shifts_and_cuts_but_keeps_colours_and_gradients():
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


def _toy_captions():
    """Three classes of four images, three captions each; classes 0 and 1 read alike."""
    directions = torch.tensor([[1.0, 0.0, 0.0], [0.9, 0.43, 0.0], [0.0, 0.2, 0.98]])
    labels = np.repeat(np.arange(3), 4)
    # Caption j of image i is its class direction plus a tag that says which caption it is.
    embeddings = torch.zeros(12, 3, 4)
    embeddings[:, :, :3] = directions[labels][:, None, :]
    embeddings[:, :, 3] = torch.arange(3.0)
    return labels, embeddings, torch.full((12,), 3)


def test_mismatches_come_from_other_classes_and_any_caption():
    labels, embeddings, counts = _toy_captions()
    rng = np.random.default_rng(0)
    uniform = MismatchSampler(labels, embeddings, counts, hard_share=0.0, hard_classes=1)
    idx = np.zeros(600, dtype=np.int64)  # all of class 0
    drawn = uniform.draw(idx, rng)
    assert not (drawn[:, :3] == embeddings[0, 0, :3]).all(dim=1).any()  # never its own class
    assert set(drawn[:, 3].tolist()) == {0.0, 1.0, 2.0}  # every caption, not just the first
    from_far = (drawn[:, 2] > 0.5).float().mean().item()
    assert 0.4 < from_far < 0.6  # two other classes, drawn alike


def test_hard_mismatches_come_from_the_nearest_class():
    labels, embeddings, counts = _toy_captions()
    hard = MismatchSampler(labels, embeddings, counts, hard_share=1.0, hard_classes=1)
    assert hard.nearest == [[1], [0], [1]]
    drawn = hard.draw(np.zeros(200, dtype=np.int64), np.random.default_rng(1))
    assert (drawn[:, :3] == embeddings[4, 0, :3]).all()  # class 1 only
    half = MismatchSampler(labels, embeddings, counts, hard_share=0.5, hard_classes=1)
    far = (half.draw(np.zeros(2000, dtype=np.int64), np.random.default_rng(2))[:, 2] > 0.5)
    assert 0.2 < far.float().mean().item() < 0.3  # half uniform, of which half is class 2
    with pytest.raises(ValueError, match="must be in"):
        MismatchSampler(labels, embeddings, counts, hard_share=1.5)


@pytest.fixture(scope="module")
def masked_data(tmp_path_factory):
    """Discs and bars with their masks: two kinds in two colours each, one pair left out."""
    folder = tmp_path_factory.mktemp("masked")
    (folder / "images").mkdir()
    (folder / "masks").mkdir()
    rows = []
    yy, xx = np.mgrid[:64, :64]
    shapes = {"apple": (xx - 32) ** 2 + (yy - 32) ** 2 < 14 ** 2,
              "banana": (abs(xx - 32) < 24) & (abs(yy - 32) < 6)}
    colours = {"red": (200, 30, 30), "green": (30, 200, 30)}
    pairs = [("fresh apple", "apple", "red"), ("green apple", "apple", "green"),
             ("green banana", "banana", "green")]
    for i in range(9):
        name, kind, colour = pairs[i % 3]
        pixels = np.full((64, 64, 3), 90 + 5 * i, np.uint8)
        pixels[shapes[kind]] = colours[colour]
        Image.fromarray(pixels).save(folder / "images" / f"{i}.png")
        Image.fromarray(shapes[kind].astype(np.uint8) * 255).save(folder / "masks" / f"{i}.png")
        rows.append({"path": f"images/{i}.png", "mask": f"masks/{i}.png",
                     "captions": [f"a {colour} {kind}", f"one {colour} {kind}"], "class": name})
    (folder / "captions.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return load_captioned_images(folder)


@pytest.fixture(scope="module")
def shape_stage(masked_data, tmp_path_factory):
    """A tiny sentence+colour TI-GAN, trained two steps: the factorised tests' shape stage."""
    from perception.text_encoder import text_dim

    out = tmp_path_factory.mktemp("shape") / "tigan.safetensors"
    spec = GanSpec("tigan", width=0.0625, text_code="sentence+colour",
                   text_dim=text_dim("sentence+colour"))
    train(masked_data, out, TrainConfig(spec=spec, steps=2, batch=4, bf16=False,
                                        standing_batches=1))
    return out


def _factorised_config(steps, shape_from):
    from perception.gan_factorised_training import factorised_spec

    return TrainConfig(spec=factorised_spec(shape_from), steps=steps, batch=4, sample_every=2,
                       checkpoint_every=2, bf16=False, shape_from=shape_from,
                       standing_batches=1)


def test_masks_are_read_beside_their_images(masked_data, tiny_data):
    assert masked_data.masks is not None and masked_data.masks.shape == (9, 1, 64, 64)
    assert masked_data.masks[0, 0, 32, 32] == 255 and masked_data.masks[0, 0, 0, 0] == 0
    assert tiny_data.masks is None  # a set without masks still loads


def test_the_factorised_generator_trains_exports_and_resumes(masked_data, shape_stage,
                                                            tmp_path):
    out = tmp_path / "f.safetensors"
    seen = []
    info = train(masked_data, out, _factorised_config(2, shape_stage),
                 report=lambda s, n, losses: seen.append(losses))
    assert {"mask", "rebuild"} <= set(seen[-1])
    shape_minutes = read_checkpoint_info(shape_stage)["train_minutes"]
    assert info["train_minutes"] >= shape_minutes == info["shape_train_minutes"]
    generator, loaded = load_generator(out)
    assert loaded["spec"]["model"] == "factorised" and not generator.training
    shape, _ = load_generator(shape_stage)
    for (name, a), b in zip(generator.shape.state_dict().items(), shape.state_dict().values(),
                            strict=True):
        assert torch.equal(a, b), name  # the shape stage is the TI-GAN, untouched
    assert (tmp_path / "f_samples" / "step000002.png").is_file()
    steps = []
    train(masked_data, out, _factorised_config(3, shape_stage),
          resume=tmp_path / "f.state.safetensors", report=lambda s, n, losses: steps.append(s))
    assert steps == [3]


def test_the_mask_and_appearance_stages_learn_from_the_renders(masked_data, shape_stage,
                                                               tmp_path):
    """Rebuilding real pictures alone teaches "red" on a bar it never saw red, and the mask
    stage finds the objects."""
    import dataclasses as dc

    from perception.gan_models import luminance
    from perception.text_encoder import shared_encoder, text_codes

    config = dc.replace(_factorised_config(80, shape_stage), lr=1e-3, sample_every=1000,
                        checkpoint_every=1000)
    out = tmp_path / "c.safetensors"
    train(masked_data, out, config)
    generator, _ = load_generator(out)
    bar = masked_data.masks[2:3].float() / 255  # a banana's outline
    text = torch.from_numpy(text_codes(shared_encoder(), ["a red banana"], "kind+colour"))
    real = masked_data.images[2:3].float() / 127.5 - 1
    with torch.inference_mode():
        painted = generator.paint(text, torch.zeros(1, generator.APPEARANCE_NOISE),
                                  luminance(real), bar)
        found = torch.sigmoid(generator.mask(real)) > 0.5
    on = painted[0][:, bar[0, 0] > 0.5].mean(dim=1)
    assert on[0] > on[1] + 0.2  # more red than green where the bar is
    overlap = (found & (bar > 0.5)).sum() / (found | (bar > 0.5)).sum()
    assert overlap > 0.8


def test_the_factorised_generator_needs_masks_and_a_shape_stage(tiny_data, masked_data,
                                                                 shape_stage, tmp_path):
    with pytest.raises(DatasetError, match="object mask"):
        train(tiny_data, tmp_path / "x.safetensors", _factorised_config(1, shape_stage))
    config = dataclasses.replace(_factorised_config(1, shape_stage), shape_from=None)
    with pytest.raises(CheckpointError, match="--shape-from"):
        train(masked_data, tmp_path / "x.safetensors", config)


def test_the_appearance_stage_meets_each_hue_alone_and_no_colourless_painted_fruit():
    from perception.gan_factorised_training import single_colour_captions
    from perception.text_encoder import split_colour

    captions = single_colour_captions(["a golden yellow banana", "ripe banana",
                                       "a greenish yellow banana"])
    # "-ish" words are not split off: "greenish yellow" is a yellow (met once already).
    assert [split_colour(c)[1] for c in captions] == ["golden yellow", "", "greenish yellow",
                                                      "golden", "yellow"]
    # A blue orange's "crisp orange" would teach that an orange may be any colour.
    assert single_colour_captions(["crisp orange", "a blue orange"], True) == ["a blue orange"]
