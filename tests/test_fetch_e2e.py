"""Whole missions in the simulator (slow: marked e2e and sim)."""

import contextlib
import io
import json

import pytest

from executive.cli import main
from executive.runner import FetchOptions, run_fetch
from sim_world.scenario import scenario_from_dict

pytestmark = [pytest.mark.e2e, pytest.mark.sim]


DEFAULT = ["fetch", "get me a fresh ripe orange from the kitchen", "--snapshots", "final"]


def _fetch(out):
    """``imagine fetch`` on the default mission into ``out``: (exit code, printed lines)."""
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main([*DEFAULT, "--out", str(out)])
    return code, printed.getvalue().strip().splitlines()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The default mission, run once for the tests that read it."""
    out = tmp_path_factory.mktemp("default") / "run"
    code, printed = _fetch(out)
    return out, code, printed


def test_the_default_mission_fetches_the_orange(default_run):
    out, code, printed = default_run
    summary = json.loads(printed[-1])
    assert code == 0 and summary["outcome"] == "fetched"
    assert summary["target_reached"] is True and summary["chosen_object"] == 0
    assert summary["wall_time_s"] < 60
    assert 0 <= summary["pose_error_max_m"] < 0.3
    for name in ("events.jsonl", "summary.json", "snapshot.txt", "imagined.png", "map.png",
                 "camera.gif"):
        assert (out / name).is_file(), name
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[0]["event"] == "start" and events[-1]["event"] == "end"
    assert any(e.get("behaviour") == "RotateScan" and e.get("status") == "SUCCESS"
               for e in events)
    assert "AlignAndApproach" in (out / "snapshot.txt").read_text()


def test_the_demo_brings_the_orange_back_to_the_robot_s_start(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["fetch", "get me a fresh ripe orange from the kitchen", "--deliver",
                 "--snapshots", "none", "--out", str(out)])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and summary["outcome"] == "delivered", summary["reason"]
    # Ground truth: the cup held the orange after the pick, and it ended by the person.
    assert summary["picked"] == 0 and summary["delivered_object"] == 0
    assert summary["held_at_end"] is None and 0 < summary["delivery_spl"] <= 1
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    done = {e["behaviour"] for e in events if e.get("status") == "SUCCESS"}
    assert {"Descend", "CheckHeld", "CarryTo", "Release"} <= done
    assert not any(e.get("fault") == "seal broke" for e in events)


def test_an_absent_object_ends_not_found_after_the_corner_tour(tmp_path):
    scenario = scenario_from_dict({
        "name": "no-orange", "seed": 3,
        "objects": [{"kind": "apple", "variant": "red", "room": "kitchen", "support": "table",
                     "position": [9.3, 1.8]},
                    {"kind": "banana", "variant": "yellow", "room": "hall"}],
        "command": {"text": "get me a fresh ripe orange from the kitchen"},
        "expect": {"target": "none"},
    })
    summary = run_fetch(FetchOptions(scenario, tmp_path / "run", snapshots="none"))
    assert summary["outcome"] == "not_found", summary["reason"]
    assert summary["target_reached"] is None and summary["chosen_object"] is None
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").open()]
    places = [e["value"] for e in events if e.get("key") == "/search/place" and e["value"]]
    assert any("corner 4" in p for p in places)  # the whole tour was done


def test_the_same_seed_gives_the_same_events(default_run, tmp_path):
    _fetch(tmp_path / "again")
    first = (default_run[0] / "events.jsonl").read_text()
    assert (tmp_path / "again" / "events.jsonl").read_text() == first


def test_an_object_behind_the_robot_on_arrival_is_found_by_the_rotation(tmp_path):
    # A test of the rotation, not of the imagined references, which vary with the seed
    # (docs/experiment-log.md): its seed is one whose references match this orange.
    scenario = scenario_from_dict({
        "name": "behind", "seed": 201,
        "objects": [{"kind": "orange", "variant": "fresh", "room": "kitchen",
                     "position": [6.0, 3.3]}],
        "command": {"text": "get me a fresh ripe orange from the kitchen"},
        "expect": {"target": 0},
    })
    summary = run_fetch(FetchOptions(scenario, tmp_path / "run", snapshots="none"))
    assert summary["outcome"] == "fetched" and summary["target_reached"] is True
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").open()]
    arrived = next(e for e in events if e.get("behaviour") == "GoToRoom"
                   and e.get("status") == "SUCCESS")
    found = next(e for e in events if e.get("behaviour") == "RotateScan"
                 and e.get("status") == "SUCCESS")
    turned_deg = float(found["message"].split("after ")[1].split(" deg")[0])
    assert turned_deg > 45 and found["t"] > arrived["t"]


def test_an_object_seen_only_from_a_corner_is_found_by_the_tour(tmp_path):
    # Behind the fridge as seen from the kitchen's goal point: both turns there fail.
    scenario = scenario_from_dict({
        "name": "behind-the-fridge", "seed": 11,
        "objects": [{"kind": "orange", "variant": "fresh", "room": "kitchen",
                     "position": [8.05, 0.25]}],
        "command": {"text": "get me a fresh ripe orange from the kitchen"},
        "expect": {"target": 0},
    })
    summary = run_fetch(FetchOptions(scenario, tmp_path / "run", snapshots="none"))
    assert summary["outcome"] == "fetched" and summary["target_reached"] is True
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").open()]
    ends = {(e["behaviour"], e["status"]) for e in events if e.get("event") == "status"}
    assert ("RotateScan", "FAILURE") in ends and ("RotateScan x2", "FAILURE") in ends
    found = next(k for k, e in enumerate(events) if e.get("status") == "SUCCESS"
                 and e.get("behaviour", "").startswith("RotateScan"))
    place = [e["value"] for e in events[:found] if e.get("key") == "/search/place"][-1]
    assert "label='corner " in place or "label='sighting " in place  # a turn on the tour


def test_a_mission_says_little_starts_at_once_and_its_live_view_follows_it(tmp_path):
    # As a user runs it: the console script, a live view on any free port.
    import subprocess
    import sys
    import time
    import urllib.request

    started = time.perf_counter()
    process = subprocess.Popen(
        [sys.executable, "-m", "executive.cli", "fetch", "get me a fresh ripe orange from the "
         "kitchen", "--out", str(tmp_path / "run"), "--view", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = [process.stdout.readline()]
    first_line_s = time.perf_counter() - started
    while not lines[-1].startswith("web view: "):
        lines.append(process.stdout.readline())
        assert lines[-1], "the view's address never came"
    url = lines[-1].split()[2]

    def tick():
        with urllib.request.urlopen(url + "api/state", timeout=10) as response:
            return json.loads(response.read())["tick"]

    deadline = time.perf_counter() + 120.0
    seen = [tick()]
    while seen[0] < 1 and time.perf_counter() < deadline:  # imagining takes the first tick
        time.sleep(0.5)
        seen[0] = tick()
    time.sleep(3.0)
    seen.append(tick())
    lines += process.stdout.readlines()
    assert process.wait(timeout=300) == 0, process.stderr.read()
    assert first_line_s < 2.0 and lines[0].startswith("imagine fetch: ")
    assert seen[1] > seen[0], seen  # the page's state follows the mission
    assert len(lines) <= 300 and json.loads(lines[-1])["outcome"] == "fetched"
    assert process.stderr.read() == ""
    replayed = _replayed_dom(tmp_path / "run")
    if replayed is not None:  # the run folder itself, replayed in a real browser
        for name in ("RotateScan", "CornerTour", "AlignAndApproach", "LastStretch"):
            assert f'data-name="{name}"' in replayed, name
        assert 'data-loaded="1"' in replayed and 'data-drawn="' in replayed


def _replayed_dom(run_dir):
    import shutil
    import subprocess

    from executive.view import replay_server

    chromium = shutil.which("chromium")
    if chromium is None:
        return None
    with replay_server(run_dir, 0) as server:
        return subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                               "--virtual-time-budget=8000", "--dump-dom", server.url],
                              capture_output=True, text=True, timeout=120, check=False).stdout
