"""The web view: the event log folded into states, the server, and a real browser on the page."""

import json
import shutil
import subprocess
import urllib.request

import numpy as np
import pytest
from PIL import Image

from executive.view import EventLog, ImageListFrames, ViewApp, ViewServer, replay_server, state_at

TREE = {"name": "Root", "kind": "sequence", "children": [
    {"name": "RotateScan", "kind": "behaviour", "children": []},
    {"name": "AlignAndApproach", "kind": "sequence", "children": [
        {"name": "DriveToBox", "kind": "behaviour", "children": []}]}]}
EVENTS = [
    {"t": 0.0, "event": "start"},
    {"t": 0.1, "event": "status", "behaviour": "RotateScan", "status": "RUNNING", "message": "a"},
    {"t": 0.1, "event": "tick", "tick": 1, "visited": ["Root", "RotateScan"]},
    {"t": 0.1, "event": "pose", "tick": 1, "estimate": [1.0, 1.0, 0.0], "truth": [1.0, 1.1, 0]},
    {"t": 0.2, "event": "frame", "index": 0},
    {"t": 0.5, "event": "status", "behaviour": "RotateScan", "status": "SUCCESS", "message": "b"},
    {"t": 0.5, "event": "blackboard", "key": "/search/match", "value": "Match(...)"},
    {"t": 0.5, "event": "path", "xy": [[1.0, 1.0], [2.0, 1.5]]},
    {"t": 0.6, "event": "tick", "tick": 6, "visited": ["Root", "AlignAndApproach", "DriveToBox"]},
    {"t": 0.6, "event": "particles", "xy": [[1.0, 1.0], [1.1, 0.9]]},
    {"t": 0.7, "event": "frame", "index": 1},
    {"t": 0.8, "event": "end", "outcome": "fetched", "reason": "stopped at the matched object"},
]


def _run_folder(path, events=EVENTS):
    path.mkdir(parents=True, exist_ok=True)
    (path / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    (path / "tree.json").write_text(json.dumps(TREE))
    (path / "map.json").write_text(json.dumps({
        "origin_xy_m": [0.0, 0.0], "resolution_m": 0.05, "rows": 80, "cols": 100, "scale": 3,
        "rooms": [{"name": "kitchen", "box": [0, 0, 5, 4]}],
        "objects": [{"label": "[0] fresh orange", "xy": [2.0, 1.5], "rgb": "rgb(240,130,20)"}]}))
    Image.fromarray(np.full((240, 300, 3), 230, np.uint8)).save(path / "map_base.png")
    frames = [Image.fromarray(np.full((120, 160, 3), v, np.uint8)) for v in (40, 200)]
    frames[0].save(path / "camera.gif", save_all=True, append_images=frames[1:])
    return path


def test_the_state_at_a_time_folds_the_events_up_to_it():
    early = state_at(EVENTS, 0.2)
    assert early.statuses["RotateScan"] == ["R", "a"] and early.visited == ["Root", "RotateScan"]
    assert early.frame == 0 and early.path == [] and early.outcome is None
    end = state_at(EVENTS)
    assert end.statuses["RotateScan"] == ["S", "b"] and "DriveToBox" in end.visited
    assert end.frame == 1 and end.path[-1] == [2.0, 1.5] and end.tick == 6
    assert end.blackboard["/search/match"] == "Match(...)" and end.outcome["outcome"] == "fetched"


def test_the_log_is_read_as_it_grows_and_a_half_written_line_waits(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_text(json.dumps(EVENTS[0]) + "\n" + '{"t": 0.1, "ev')
    log = EventLog(path)
    assert len(log.read()) == 1
    with path.open("a") as f:
        f.write('ent": "tick", "tick": 1, "visited": []}\n')
    assert [e["event"] for e in log.read()] == ["start", "tick"]


def _get(url):
    with urllib.request.urlopen(url, timeout=10) as response:
        return response.read()


def test_the_replay_server_serves_the_page_the_states_and_the_pictures(tmp_path):
    run = _run_folder(tmp_path / "run")
    with replay_server(run, 0) as server:
        assert b"robot-can-imagine" in _get(server.url)
        meta = json.loads(_get(server.url + "api/meta"))
        assert meta["live"] is False and meta["tree"]["name"] == "Root" and meta["frames"] == 2
        assert meta["times"][0] == 0.0 and meta["times"][-1] == 0.8
        state = json.loads(_get(server.url + "api/state?t=0.2"))
        assert state["statuses"]["RotateScan"][0] == "R"
        assert _get(server.url + "api/frame/1.png")[:4] == b"\x89PNG"
        assert _get(server.url + "api/map.png")[:4] == b"\x89PNG"
        with pytest.raises(urllib.error.HTTPError):
            _get(server.url + "api/frame/7.png")


def test_the_live_server_follows_the_log_as_it_grows(tmp_path):
    run = _run_folder(tmp_path / "run", EVENTS[:3])
    frames = []
    with ViewServer(ViewApp(run, ImageListFrames(frames), live=True), 0) as server:
        assert json.loads(_get(server.url + "api/state"))["tick"] == 1
        with (run / "events.jsonl").open("a") as f:
            f.write("".join(json.dumps(e) + "\n" for e in EVENTS[3:9]))
        frames.append(Image.new("RGB", (32, 24)))
        state = json.loads(_get(server.url + "api/state"))
        assert state["tick"] == 6 and state["live"] is True
        assert _get(server.url + "api/frame/0.png")[:4] == b"\x89PNG"


def test_a_folder_with_no_event_log_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"no events\.jsonl"):
        replay_server(tmp_path, 0)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _chromium(*args):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--virtual-time-budget=8000", "--window-size=1280,1000", *args],
                          capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (make system-packages)")
def test_the_replay_page_draws_the_tree_the_camera_and_the_map_in_a_browser(tmp_path):
    run = _run_folder(tmp_path / "run")
    with replay_server(run, 0) as server:
        dom = _chromium("--dump-dom", server.url).stdout
        shot = tmp_path / "page.png"
        _chromium(f"--screenshot={shot}", server.url)
    for name in ("RotateScan", "AlignAndApproach", "DriveToBox"):
        assert f'data-name="{name}"' in dom, name
    assert 'id="camera"' in dom and 'data-loaded="1"' in dom  # the frame was drawn
    assert 'data-drawn="6"' in dom  # the map canvas was drawn at the last tick
    assert "fetched: stopped at the matched object" in dom
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=np.float32)
    assert pixels.std() > 10  # a page with content, not a blank screen
