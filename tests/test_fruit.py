import colorsys

import numpy as np
import pytest
from PIL import Image

from sim_world.fruit import VARIANTS, fruit_asset


@pytest.mark.parametrize(("kind", "variant"), [(k, v) for k, vs in VARIANTS.items() for v in vs])
def test_every_variant_writes_a_mesh_and_texture(kind, variant, tmp_path):
    asset = fruit_asset(kind, variant, 5, tmp_path)
    text = asset.mesh_path.read_text()
    assert text.count("\nv ") > 100 and text.count("\nvt ") > 100 and text.count("\nf ") > 100
    tex = np.asarray(Image.open(asset.texture_path))
    assert tex.shape[2] == 3 and tex.dtype == np.uint8
    sizes = sorted(2 * h for h in asset.half_extents_m)
    assert 0.03 < sizes[0] and sizes[-1] < 0.3


def test_shapes_are_what_they_are():
    apple = fruit_asset("apple", "red", 1)
    banana = fruit_asset("banana", "yellow", 1)
    ax, ay, az = apple.half_extents_m
    assert abs(ax - ay) / ax < 0.15 and 0.6 < az / ax < 1.3  # round
    bx, by, bz = banana.half_extents_m
    assert bx > 2.5 * bz and by > 1.2 * bz  # long, lying on its side, curved in the x-y plane


def test_cache_reuses_files_and_seeds_change_instances(tmp_path):
    a = fruit_asset("orange", "fresh", 3, tmp_path)
    stamp = a.mesh_path.stat().st_mtime_ns
    again = fruit_asset("orange", "fresh", 3, tmp_path)
    assert again.mesh_path == a.mesh_path and again.mesh_path.stat().st_mtime_ns == stamp
    other = fruit_asset("orange", "fresh", 4, tmp_path)
    assert other.mesh_path != a.mesh_path
    assert other.half_extents_m != a.half_extents_m


def _hue_deg(rgb):
    return colorsys.rgb_to_hsv(*rgb)[0] * 360


def test_variant_colours_are_right():
    assert _hue_deg(fruit_asset("apple", "red", 1).mean_rgb) < 15 or _hue_deg(
        fruit_asset("apple", "red", 1).mean_rgb) > 340
    assert 70 < _hue_deg(fruit_asset("apple", "green", 1).mean_rgb) < 140
    assert 40 < _hue_deg(fruit_asset("banana", "yellow", 1).mean_rgb) < 65
    assert 20 < _hue_deg(fruit_asset("orange", "fresh", 1).mean_rgb) < 40
    fresh, greenish = (fruit_asset("orange", v, 1).mean_rgb for v in ("fresh", "greenish"))
    assert _hue_deg(greenish) > _hue_deg(fresh) + 5  # towards green
    rotten = fruit_asset("banana", "rotten", 1).mean_rgb
    assert sum(rotten) < sum(fruit_asset("banana", "yellow", 1).mean_rgb) - 0.3  # darker


def test_unknown_variant_names_the_allowed_ones():
    with pytest.raises(ValueError, match="allowed: fresh, greenish, rotten"):
        fruit_asset("orange", "blue", 1)
    with pytest.raises(ValueError, match="allowed: apple, orange, banana"):
        fruit_asset("pear", "green", 1)


def _make_fruit(cache_dir):
    from sim_world.fruit import fruit_asset

    return [fruit_asset("orange", "fresh", 7000 + s, cache_dir).mean_rgb for s in range(12)]


def test_processes_generating_the_same_fruit_at_once_all_succeed(tmp_path):
    # Evaluation workers run the same scenario with both detectors at the same moment.
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(4) as pool:
        results = pool.map(_make_fruit, [tmp_path] * 4)
    assert all(r == results[0] for r in results)
    assert not list(tmp_path.rglob("*.tmp")) and not list(tmp_path.rglob(".*"))
