import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from executive.cli import main


def test_help_for_every_sub_command(capsys):
    for cmd in ("fetch", "replay", "scene", "map", "hear", "parse", "picture", "dataset", "train",
                "tree", "evaluate"):
        assert main([cmd, "--help"]) == 0
        assert "usage: imagine " + cmd in capsys.readouterr().out


def test_usage_errors_are_one_line_and_exit_2(capsys):
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "invalid choice" in err
    assert main(["scene"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["train", "--ema-decay", "1", "--out", "g.safetensors"]) == 2
    assert "--ema-decay must be in [0, 1)" in capsys.readouterr().err
    assert main(["train", "--hard-negatives", "1.5", "--out", "g.safetensors"]) == 2
    assert "--hard-negatives must be in [0, 1]" in capsys.readouterr().err


def test_evaluate_refuses_bad_input_in_one_line(capsys, tmp_path):
    assert main(["evaluate", "no-such-suite", "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "shipped suites: absent, deliver, disambiguation, faults, furniture, standard" in err
    assert main(["evaluate", "absent", "--workers", "0", "--out", str(tmp_path / "e")]) == 2
    assert "--workers 0" in capsys.readouterr().err
    assert main(["evaluate", "absent", "--seeds", "0", "--out", str(tmp_path / "e")]) == 2
    assert "--seeds 0: need 1 or more" in capsys.readouterr().err
    assert main(["evaluate", "absent", "--gan-scores", str(tmp_path / "none.safetensors"),
                 "--out", str(tmp_path / "e")]) == 2
    assert "no such generator" in capsys.readouterr().err


def test_parse_prints_room_and_description_as_json(capsys):
    import json

    assert main(["parse", "Fetch me a fresh red round apple from Hall"]) == 0
    assert json.loads(capsys.readouterr().out) == {"room": "hall",
                                                   "description": "fresh red round apple"}
    assert main(["parse", "get me an apple from the garage"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "known rooms: bedroom, hall, kitchen, living room" in err


@pytest.mark.sim
def test_scene_writes_the_three_pictures(tmp_path, capsys):
    assert main(["scene", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / n) for n in ("top_down.png", "camera.png", "lidar.png")]
    top = np.asarray(Image.open(tmp_path / "top_down.png"))
    cam = np.asarray(Image.open(tmp_path / "camera.png"))
    assert top.shape[0] > 400 and cam.shape == (240, 320, 3)
    assert cam.std() > 10  # a real render, not a blank image


@pytest.mark.sim
def test_console_script_prints_only_its_own_output(tmp_path):
    # pybullet's C banner must not reach stdout or stderr.
    run = subprocess.run([sys.executable, "-m", "executive.cli", "scene", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120, check=False)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""
    assert len(run.stdout.splitlines()) == 3


@pytest.mark.sim
def test_map_writes_yaml_pgm_and_a_preview(tmp_path, capsys):
    from navigation.occupancy_grid import OccupancyGrid

    out = tmp_path / "maps" / "house.yaml"
    assert main(["map", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out), str(out.with_suffix(".pgm")), str(out.with_suffix(".png"))]
    grid = OccupancyGrid.load(out)
    assert grid.resolution_m == 0.05 and grid.occupied.sum() > 1000


def test_map_wants_a_yaml_path(tmp_path, capsys):
    assert main(["map", "--out", str(tmp_path / "house.pgm")]) == 2
    assert "must name a .yaml file" in capsys.readouterr().err


def test_the_cli_offers_every_text_code_and_framing():
    # The parser names them as literals (the CLI imports the models and the simulator
    # lazily); they must stay the modules' own lists.
    from executive.cli import build_parser
    from perception.text_encoder import TEXT_CODES
    from sim_world.dataset import FRAMINGS

    choices = {}
    for action in build_parser()._subparsers._group_actions[0].choices.values():
        for option in action._actions:
            for flag in ("--text-code", "--framing"):
                if flag in option.option_strings:
                    choices[flag] = tuple(option.choices)
    # kind+colour is the factorised generator's own, never chosen.
    assert choices["--text-code"] == tuple(c for c in TEXT_CODES if c != "kind+colour")
    assert set(choices["--framing"]) == set(FRAMINGS)


def test_help_states_the_defaults(capsys):
    assert main(["fetch", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "(default: final)" in out and "(default: imagination)" in out
    assert main(["replay", "--help"]) == 0
    assert "(default: 8765)" in capsys.readouterr().out


def test_the_gui_without_a_display_is_refused_at_once(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["fetch", "get me an apple from the hall", "--gui"]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "DISPLAY" in captured.err and captured.out == ""


def test_replay_refuses_a_folder_without_a_run_and_a_bad_port(capsys, tmp_path):
    assert main(["replay", str(tmp_path)]) == 2
    assert "no events.jsonl" in capsys.readouterr().err
    assert main(["replay", str(tmp_path), "--port", "70000"]) == 2
    assert "--port 70000" in capsys.readouterr().err


def test_the_unicode_tree_draws_branches_and_the_ascii_one_does_not(capsys):
    assert main(["tree", "--format", "unicode"]) == 0
    unicode = capsys.readouterr().out
    assert main(["tree"]) == 0
    ascii_tree = capsys.readouterr().out
    assert "├── " in unicode and "└── " in unicode and "├" not in ascii_tree
    assert len(unicode.strip().splitlines()) == len(ascii_tree.strip().splitlines()) <= 120


def test_a_closed_pipe_ends_quietly_with_exit_0():
    run = subprocess.run(f"{sys.executable} -m executive.cli tree | head -1", shell=True,
                         capture_output=True, text=True, timeout=120, check=False,
                         executable="/bin/bash")
    code = subprocess.run(["bash", "-c", f"set -o pipefail; {sys.executable} -m executive.cli "
                           "tree --format unicode | head -2"], capture_output=True, text=True,
                          timeout=120, check=False)
    assert run.stdout.strip() == "/_/ Executive" and run.stderr == ""
    assert code.returncode == 0 and code.stderr == ""


def test_scene_lists_what_a_scenario_holds(capsys):
    assert main(["scene", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "scenario kitchen-orange (seed 7)"
    assert any(line.startswith("[0] fresh orange in the kitchen at (8.20, 2.90)")
               for line in lines)
    assert any("on the kitchen table" in line for line in lines)
    assert lines[-1] == "expected: object [0]"


def _one_error(capsys, *words):
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1, captured
    assert "Traceback" not in captured.err
    for word in words:
        assert word in captured.err, captured.err
    return captured.err


@pytest.mark.parametrize(("command", "says"), [
    ("", "empty"),
    ("   ", "empty"),
    ("bring the apple from the kitchen or the bedroom", "2 rooms"),
    ("get me an apple from the attic", "unknown room"),
    ("get me a spoon from the kitchen", "no object"),
    ("get me an apple from the kitchen " + "please " * 80, "at most 500"),
])
def test_fetch_refuses_a_command_it_could_not_act_on_before_any_work(capsys, tmp_path,
                                                                       command, says):
    assert main(["fetch", command, "--out", str(tmp_path / "run")]) == 2
    _one_error(capsys, says)
    assert not (tmp_path / "run").exists()


def test_fetch_refuses_a_negative_seed(capsys):
    assert main(["fetch", "get me an apple from the hall", "--seed", "-1"]) == 2
    _one_error(capsys, "--seed -1")


def _wav(path, seconds, cut=False):
    import wave

    samples = (np.sin(np.arange(int(16000 * seconds)) / 5) * 8000).astype("<i2").tobytes()
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(samples)
    if cut:
        data = path.read_bytes()
        path.write_bytes(data[:-1])  # the last sample's second byte gone
    return path


@pytest.mark.parametrize(("seconds", "cut", "says"), [
    (1.0, True, "middle of a sample"),
    (31.0, False, "at most 30 s"),
])
def test_fetch_refuses_audio_it_could_not_hear_before_any_work(capsys, tmp_path, seconds, cut,
                                                                says):
    wav = _wav(tmp_path / "a.wav", seconds, cut)
    assert main(["fetch", "--audio", str(wav), "--out", str(tmp_path / "run")]) == 2
    _one_error(capsys, says)


def test_fetch_refuses_an_old_run_folder_unless_forced_and_clears_only_a_run(capsys, tmp_path):
    from executive import cli

    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text("{}")
    (old / "camera.gif").write_text("old")
    assert main(["fetch", "get me an apple from the hall", "--out", str(old)]) == 2
    _one_error(capsys, "--force")
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep me")
    assert main(["fetch", "get me an apple from the hall", "--out", str(other), "--force"]) == 2
    _one_error(capsys, "holds no run")
    assert (other / "mine.txt").read_text() == "keep me"
    # With --force a run folder is cleared before the mission starts.
    _, out = cli._fetch_input(cli.build_parser().parse_args(
        ["fetch", "get me an apple from the hall", "--out", str(old), "--force"]))
    assert out == old and not old.exists()


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_evaluate_refuses_a_timeout_that_is_no_time(capsys, tmp_path, value):
    assert main(["evaluate", "absent", "--timeout-s", value, "--out", str(tmp_path / "e")]) == 2
    _one_error(capsys, "--timeout-s")


@pytest.mark.parametrize("scale", ["0", "-1", "17"])
def test_picture_refuses_a_scale_out_of_range(capsys, tmp_path, scale):
    assert main(["picture", "an apple", "--scale", scale, "--out", str(tmp_path / "a.png")]) == 2
    _one_error(capsys, "--scale")


def test_house_writes_a_house_file_that_scene_draws_and_refuses_bad_input(capsys, tmp_path):
    out = tmp_path / "flat.toml"
    assert main(["house", "--seed", "4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "generated-4" in printed and out.is_file()
    assert main(["house", "--seed", "4", "--out", str(out)]) == 2
    assert "exists; give --force" in capsys.readouterr().err
    assert main(["house", "--seed", "-3", "--out", str(tmp_path / "x.toml")]) == 2
    assert main(["house", "--seed", "1", "--out", str(tmp_path / "x.txt")]) == 2
    capsys.readouterr()
    assert main(["scene", "--house", str(out), "--list"]) == 0
    listed = capsys.readouterr().out
    assert "kitchen" in listed and "hall" in listed
    assert main(["scene", "--house", str(tmp_path / "none.toml"), "--list"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.toml: no such file" in err
