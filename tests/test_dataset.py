import json

import numpy as np
import pytest
from PIL import Image

from perception.errors import DatasetError
from perception.gan_training import load_captioned_images
from sim_world.dataset import (
    HELD_OUT,
    TRAINING_CLASSES,
    DatasetConfig,
    attributes_for,
    captions_for,
    heldout_captions,
    render_dataset,
)


def test_training_classes_are_the_papers_six_plus_greens_and_hold_out_the_test_variants():
    assert set(TRAINING_CLASSES) == {"fresh apple", "rotten apple", "fresh banana",
                                     "rotten banana", "fresh orange", "rotten orange",
                                     "green apple", "green banana"}
    assert not set(TRAINING_CLASSES.values()) & set(HELD_OUT)
    assert ("orange", "greenish") in HELD_OUT and ("banana", "reddish") in HELD_OUT


def test_captions_talk_about_colour_texture_shape_and_size():
    rng = np.random.default_rng(0)
    a = attributes_for("banana", "yellow", 1.1, rng)
    caps = captions_for(a)
    assert len(caps) == 8 and all("banana" in c for c in caps)
    text = " ".join(caps)
    assert a.colour in text and a.texture in text and a.shape in text and "large" in text
    rotten = captions_for(attributes_for("orange", "rotten", 1.0, rng))
    assert any(w in " ".join(rotten) for w in ("rotten", "spoiled", "decaying", "mouldy"))
    tinge = attributes_for("orange", "greenish", 1.0, rng)
    assert any("green" in c for c in captions_for(tinge))
    held = heldout_captions(a)
    assert not set(held) & set(caps)


def test_render_a_small_set_in_the_documented_format(tmp_path):
    config = DatasetConfig(per_class=2, views_per_instance=2, classes=("fresh apple",
                                                                      "green banana"))
    assert render_dataset(tmp_path, config) == 4
    rows = [json.loads(line) for line in (tmp_path / "captions.jsonl").read_text().splitlines()]
    assert [r["class"] for r in rows] == ["fresh apple"] * 2 + ["green banana"] * 2
    for r in rows:
        img = np.asarray(Image.open(tmp_path / r["path"]))
        assert img.shape == (64, 64, 3) and img.std() > 5
        assert r["attributes"]["kind"] in r["captions"][0]
    meta = json.loads((tmp_path / "dataset.json").read_text())
    assert meta["images"] == 4 and ["orange", "greenish"] in meta["held_out"]
    data = load_captioned_images(tmp_path)
    assert data.images.shape == (4, 3, 64, 64) and data.class_names == ["fresh apple",
                                                                        "green banana"]


def test_bad_dataset_folders_say_what_is_wrong(tmp_path):
    with pytest.raises(DatasetError, match=r"no captions\.jsonl"):
        load_captioned_images(tmp_path)
    (tmp_path / "captions.jsonl").write_text('{"path": "a.png"}\n')
    with pytest.raises(DatasetError, match=r"captions\.jsonl:1: needs JSON with path"):
        load_captioned_images(tmp_path)
    (tmp_path / "captions.jsonl").write_text(
        '{"path": "a.png", "captions": ["x"], "class": "c"}\n')
    with pytest.raises(DatasetError, match=r"cannot read image a\.png"):
        load_captioned_images(tmp_path)
    with pytest.raises(ValueError, match="unknown classes"):
        DatasetConfig(classes=("pear",))
