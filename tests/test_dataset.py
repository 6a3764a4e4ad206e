import json

import numpy as np
import pytest
from PIL import Image

from perception.errors import DatasetError
from perception.gan_training import load_captioned_images
from sim_world.dataset import (
    HELD_OUT,
    HELD_OUT_HUES,
    RECOLOURED_CLASSES,
    RECOLOURS,
    TINGED_CLASSES,
    TRAINING_CLASSES,
    DatasetConfig,
    attributes_for,
    captions_for,
    frame_fruit,
    heldout_captions,
    heldout_pair_captions,
    mesh_points,
    projected_box,
    render_dataset,
)
from sim_world.fruit import STEM_BAND, recoloured_texture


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
        # The mask covers the fruit: its pixels are the picture's coloured ones.
        mask = np.asarray(Image.open(tmp_path / r["mask"])) > 127
        assert mask.shape == (64, 64) and 0.01 < mask.mean() < 0.7
        spread = img.astype(int).max(axis=2) - img.astype(int).min(axis=2)
        assert spread[mask].mean() > 2 * spread[~mask].mean()  # fruit saturated, backdrop muted
    meta = json.loads((tmp_path / "dataset.json").read_text())
    assert meta["images"] == 4 and ["orange", "greenish"] in meta["held_out"]
    data = load_captioned_images(tmp_path)
    assert data.images.shape == (4, 3, 64, 64) and data.class_names == ["fresh apple",
                                                                        "green banana"]
    assert data.masks is not None and data.masks.shape == (4, 1, 64, 64)


def test_the_held_out_pairs_are_phrased_as_no_training_caption_is():
    assert set(HELD_OUT_HUES) == set(HELD_OUT)
    trained = {c for name, (kind, variant) in TRAINING_CLASSES.items() for draw in range(20)
               for c in captions_for(attributes_for(kind, variant, 1.0,
                                                    np.random.default_rng(draw)))}
    for kind, variant in HELD_OUT:
        captions = heldout_pair_captions(kind, variant)
        assert len(captions) == 16 and all(kind in c for c in captions)
        assert not set(captions) & trained
    assert "an orange with a greenish tinge" in heldout_pair_captions("orange", "greenish")
    assert "a yellow apple" in heldout_pair_captions("apple", "yellow")


def test_a_projected_framing_set_says_so_and_an_unknown_framing_is_refused(tmp_path):
    config = DatasetConfig(per_class=1, classes=("green banana",), framing="projected")
    assert render_dataset(tmp_path, config) == 1
    assert json.loads((tmp_path / "dataset.json").read_text())["config"]["framing"] == "projected"
    with pytest.raises(ValueError, match="allowed sphere, projected"):
        DatasetConfig(framing="tight")


# Hues (degrees) of the held-out pairs' telling colours: the greenish orange's tinge, the
# reddish banana's and the yellow apple's peel (sim_world.fruit's base colours).
_HELD_OUT_HUES = {("orange", "greenish"): 77.0, ("banana", "reddish"): 2.0,
                  ("apple", "yellow"): 48.0}


def _hue_gap(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_recoloured_classes_stay_far_from_the_held_out_pairs():
    assert set(_HELD_OUT_HUES) == set(HELD_OUT)
    for name, (kind, colour) in RECOLOURED_CLASSES.items():
        hue, words = RECOLOURS[colour]
        assert name not in TRAINING_CLASSES and kind in name and colour in name
        for (held_kind, variant), held_hue in _HELD_OUT_HUES.items():
            if held_kind == kind:
                assert _hue_gap(hue, held_hue) >= 60.0, (name, variant)
                banned = {"orange": "green", "banana": "red", "apple": "yellow"}[kind]
                assert not any(banned in w for w in words), (name, words)


def test_tinged_classes_stay_far_from_the_held_out_pairs_and_name_their_tinge():
    for name, (kind, hue) in TINGED_CLASSES.items():
        tinge = name.split()[0]
        assert (kind, tinge) not in HELD_OUT and kind in name
        for (held_kind, variant), held_hue in _HELD_OUT_HUES.items():
            if held_kind == kind:
                assert _hue_gap(hue, held_hue) >= 60.0, (name, variant)
        words = {attributes_for(kind, tinge, 1.0, np.random.default_rng(k)).colour
                 for k in range(40)}
        banned = {"orange": "green", "banana": "red", "apple": "yellow"}[kind]
        assert not any(banned in w for w in words)
        assert any(tinge in w for w in words)


def test_recolouring_turns_the_peel_and_keeps_the_stem_band_and_shading():
    rng = np.random.default_rng(0)
    texture = np.zeros((256, 64, 3), np.uint8)
    texture[...] = (200, 120, 20)  # orange
    texture[100:, :32] = (100, 60, 10)  # a darker patch of the same hue
    texture += rng.integers(0, 6, texture.shape).astype(np.uint8)
    out = recoloured_texture(texture, 220.0)
    band = int(256 * STEM_BAND)
    assert np.array_equal(out[:band], texture[:band])
    hsv_in = np.asarray(Image.fromarray(texture[band:]).convert("HSV")).astype(float)
    hsv_out = np.asarray(Image.fromarray(out[band:]).convert("HSV")).astype(float)
    assert np.median(hsv_out[..., 0]) * 360 / 256 == pytest.approx(220.0, abs=3.0)
    assert np.abs(hsv_out[..., 1:] - hsv_in[..., 1:]).mean() < 4.0
    r, g, b = out[band:, 40].mean(axis=0)
    assert b > r and b > g  # blue
    assert out[200, 0].sum() < out[200, 40].sum()  # the dark patch stays darker


def test_recoloured_images_come_after_the_same_training_images(tmp_path):
    plain, mixed = tmp_path / "plain", tmp_path / "mixed"
    classes = ("fresh orange",)
    assert render_dataset(plain, DatasetConfig(per_class=1, classes=classes)) == 1
    config = DatasetConfig(per_class=1, classes=classes, recoloured=1)
    assert render_dataset(mixed, config) == config.images == 1 + len(RECOLOURED_CLASSES)
    assert np.array_equal(np.asarray(Image.open(plain / "images/00000.png")),
                          np.asarray(Image.open(mixed / "images/00000.png")))
    rows = [json.loads(line) for line in (mixed / "captions.jsonl").read_text().splitlines()]
    assert [r["class"] for r in rows] == ["fresh orange", *RECOLOURED_CLASSES]
    for row in rows[1:]:
        kind, colour = RECOLOURED_CLASSES[row["class"]]
        assert row["attributes"]["colour"] in RECOLOURS[colour][1]
        assert all(kind in c for c in row["captions"])
    blue = np.asarray(Image.open(mixed / rows[1 + list(RECOLOURED_CLASSES).index(
        "blue orange")]["path"])).reshape(-1, 3).astype(int)
    assert (blue[:, 2] - blue[:, 0] > 60).mean() > 0.1  # a blue fruit in the picture
    meta = json.loads((mixed / "dataset.json").read_text())
    assert meta["recoloured_classes"] == list(RECOLOURED_CLASSES)
    with pytest.raises(ValueError, match="recoloured -1"):
        DatasetConfig(recoloured=-1)


def test_tinged_images_come_last_labelled_with_their_kinds_fresh_class(tmp_path):
    config = DatasetConfig(per_class=1, classes=("fresh orange",), tinged=1)
    assert render_dataset(tmp_path, config) == config.images == 1 + len(TINGED_CLASSES)
    rows = [json.loads(line) for line in (tmp_path / "captions.jsonl").read_text().splitlines()]
    assert [r["class"] for r in rows] == ["fresh orange", "fresh banana", "fresh orange"]
    assert [r["attributes"]["variant"] for r in rows[1:]] == ["greenish", "reddish"]
    assert json.loads((tmp_path / "dataset.json").read_text())["tinged_classes"] == list(
        TINGED_CLASSES)
    hue = np.asarray(Image.open(tmp_path / "images/00002.png").convert("HSV"))[..., 0]
    plain = np.asarray(Image.open(tmp_path / "images/00000.png").convert("HSV"))[..., 0]
    # The reddish orange's peel is redder (lower hue) than the plain orange's.
    assert np.median(hue[24:40, 24:40]) < np.median(plain[24:40, 24:40])


def test_the_elongated_framing_frames_bananas_by_their_picture_and_round_fruit_by_sphere(
        tmp_path):
    def image(cls, framing):
        out = tmp_path / f"{cls}-{framing}".replace(" ", "-")
        render_dataset(out, DatasetConfig(per_class=1, classes=(cls,), framing=framing))
        return np.asarray(Image.open(out / "images/00000.png"))

    for cls, same_as, not_as in (("fresh banana", "projected", "sphere"),
                                 ("fresh apple", "sphere", "projected")):
        elongated = image(cls, "elongated")
        assert np.array_equal(elongated, image(cls, same_as)), cls
        assert not np.array_equal(elongated, image(cls, not_as)), cls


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
