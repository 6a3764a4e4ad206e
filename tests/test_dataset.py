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
    frame_fruit,
    heldout_captions,
    mesh_points,
    projected_box,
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


def _rod(length: float = 0.19, thickness: float = 0.03) -> np.ndarray:
    """A banana-like point cloud: long along x, thin in y and z."""
    rng = np.random.default_rng(3)
    return rng.uniform(-0.5, 0.5, (300, 3)) * [length, thickness, thickness] + [0, 0, 0.02]


@pytest.mark.parametrize("towards_eye", [(0.0, -1.0, 0.3), (1.0, 0.0, 0.2), (0.3, -0.4, 1.0)])
@pytest.mark.parametrize("fill", [0.45, 0.85])
def test_framing_makes_the_fruit_span_its_share_of_the_frame_from_any_side(towards_eye, fill):
    points = _rod()
    eye, target = frame_fruit(points, np.array(towards_eye), 40.0, fill, centre=np.array([0.05, 0]))
    middle, side, _ = projected_box(points, eye, target, 40.0)
    assert side == pytest.approx(fill, abs=0.02)
    assert middle == pytest.approx([0.05, 0.0], abs=0.02)


def test_a_rod_seen_end_on_is_framed_closer_than_one_seen_from_the_side():
    points = _rod()
    side_on, t1 = frame_fruit(points, np.array([0.0, -1.0, 0.2]), 40.0, 0.6)
    end_on, t2 = frame_fruit(points, np.array([1.0, 0.0, 0.2]), 40.0, 0.6)
    assert np.linalg.norm(end_on - t2) < 0.5 * np.linalg.norm(side_on - t1)


def test_mesh_points_reads_an_obj_files_vertices(tmp_path):
    obj = tmp_path / "m.obj"
    obj.write_text("# x\nv 0 0 0\nv 1 2 3\nvt 0.5 0.5\nvn 0 0 1\nf 1 2 2\n")
    assert mesh_points(obj).tolist() == [[0, 0, 0], [1, 2, 3]]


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


def test_a_projected_framing_set_says_so_and_an_unknown_framing_is_refused(tmp_path):
    config = DatasetConfig(per_class=1, classes=("green banana",), framing="projected")
    assert render_dataset(tmp_path, config) == 1
    assert json.loads((tmp_path / "dataset.json").read_text())["config"]["framing"] == "projected"
    with pytest.raises(ValueError, match="allowed sphere, projected"):
        DatasetConfig(framing="tight")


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
