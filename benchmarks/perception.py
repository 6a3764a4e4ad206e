"""Perception figures on this machine: speed of each piece, speech accuracy, proposal recall.

Prints, as one JSON object on its last line:
- ``proposals_ms``: median of box proposals (edges and colour blobs) plus the colour filter
  on a 320x240 frame (``..._edges_only``: the edge proposals alone, in the same run);
- ``similarity_16_ms``: median deep similarity of 16 crops against 4 imagined images
  (their features computed once, as during a search);
- ``tracker_ms``: median CSRT update while the robot turns towards a fruit;
- ``speech_word_accuracy``: 1 - word error rate over ten commands synthesised with espeak-ng
  in two voices at two speaking rates (``..._issue_commands``: the issue's four only);
- ``proposal_recall``: share of visible fruit (ground truth from the segmentation buffer,
  40 pixels or more) with a proposal of IoU >= 0.5, over frames rendered from every room's
  goal and corners in several seeded scenes;
- ``proposal_recall_after_colour``: the same after the colour filter, with the colours of
  images imagined from a description of that fruit (as a mission imagines them: 4 kept of
  32 draws, the classifier ranking them), the colour blobs' boxes added to the edge
  proposals as the matcher adds them (``..._edges_only``: without them);
- ``false_boxes_removed``: share of the edge proposals not on that fruit which the colour
  filter removes;
- ``size_right_kept`` / ``size_false_removed``: of the edge boxes kept by the colour filter, the
  share on the described fruit that the laser's size check keeps, and the share of the others
  it removes;
- ``auc_deep`` / ``auc_colour`` / ``auc_score``: ROC AUC of telling the described fruit's box
  from the other boxes that pass both filters, by the deep similarity (object on a neutral
  background), by the colour-histogram agreement, and by the match score (their geometric
  mean); ``precision_at_threshold`` / ``recall_at_threshold`` at MatchConfig's threshold;
- ``similarity_threshold``: the threshold with the best F1 of the match score, with the median
  scores of right and other boxes.

    .venv/bin/python benchmarks/perception.py [--scenes N] [--first-seed S]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.services import shipped_imaginer  # noqa: E402
from executive.tree import IMAGINE_POOL  # noqa: E402
from perception.command import words_of  # noqa: E402
from perception.geometry import Extent, SizePrior, box_extent  # noqa: E402
from perception.matcher import IMAGINED_THRESHOLD, Imagined, imagined_colours, score_frame  # noqa: E402
from perception.proposals import (  # noqa: E402
    Box,
    colour_mask,
    coloured_proposals,
    filter_by_colour,
    propose_boxes,
)
from perception.similarity import DeepSimilarity  # noqa: E402
from perception.speech import Transcriber, read_wav  # noqa: E402
from perception.tracker import Tracker  # noqa: E402
from sim_world.house import DEFAULT_HOUSE  # noqa: E402
from sim_world.scenario import scenario_from_dict  # noqa: E402
from sim_world.world import World  # noqa: E402

SPEECH_COMMANDS = (
    "get me a fresh ripe orange from the kitchen",
    "could you bring the yellow banana in the living room please",
    "throw away rotten orange from the kitchen",
    "fetch me a fresh red round apple from hall",
    "bring me an orange with a greenish tinge from the kitchen",
    "get me a reddish banana from the bedroom",
    "find the green apple in the drawing room",
    "please bring me a small rotten apple from the lounge",
    "can you fetch the curved green banana from the hallway",
    "give me a bright orange from the bedroom",
)
VOICES = ("en-us", "en-gb")
RATES_WPM = (130, 170)
DESCRIPTIONS = {
    ("apple", "red"): "a fresh red apple", ("apple", "green"): "a green apple",
    ("apple", "yellow"): "a yellow apple", ("apple", "rotten"): "a rotten apple",
    ("orange", "fresh"): "a fresh orange",
    ("orange", "greenish"): "an orange with a greenish tinge",
    ("orange", "rotten"): "a rotten orange", ("banana", "yellow"): "a ripe yellow banana",
    ("banana", "green"): "a green banana", ("banana", "reddish"): "a reddish banana",
    ("banana", "rotten"): "a rotten banana",
}


def _word_errors(ref: list[str], hyp: list[str]) -> int:
    d = list(range(len(hyp) + 1))
    for i, r in enumerate(ref, 1):
        prev, d[0] = d[0], i
        for j, h in enumerate(hyp, 1):
            prev, d[j] = d[j], min(d[j] + 1, d[j - 1] + 1, prev + (r != h))
    return d[-1]


def speech_accuracy(commands: tuple[str, ...] = SPEECH_COMMANDS) -> tuple[float, int]:
    """(word accuracy, clips) over the synthesised commands."""
    if shutil.which("espeak-ng") is None:
        raise SystemExit("benchmarks/perception.py: needs espeak-ng (apt-get install espeak-ng)")
    transcriber = Transcriber(DEFAULT_HOUSE.room_aliases)
    errors = words = clips = 0
    with tempfile.TemporaryDirectory() as tmp:
        for voice in VOICES:
            for rate in RATES_WPM:
                for text in commands:
                    wav = Path(tmp) / "c.wav"
                    subprocess.run(["espeak-ng", "-v", voice, "-s", str(rate), "-w", str(wav),
                                    text], check=True, capture_output=True)
                    heard = transcriber.transcribe_samples(read_wav(wav))
                    errors += _word_errors(words_of(text), words_of(heard))
                    words += len(words_of(text))
                    clips += 1
    return 1.0 - errors / words, clips


def _scene(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    room = DEFAULT_HOUSE.rooms[seed % len(DEFAULT_HOUSE.rooms)].name
    kinds = list(DESCRIPTIONS)
    picks = rng.choice(len(kinds), size=5, replace=False)
    objects = [{"kind": kinds[i][0], "variant": kinds[i][1], "room": room,
                "support": "table" if n == 0 else "floor"} for n, i in enumerate(picks)]
    return {"name": f"bench-{seed}", "seed": seed, "objects": objects,
            "lighting": {"randomise": True}}


Seen = list[tuple[tuple[str, str], Box]]


def rendered_frames(scenes: int, first_seed: int = 100
                    ) -> list[tuple[np.ndarray, Seen, Callable[[Box], Extent | None]]]:
    """Frames with their visible fruit and the laser's size of a box in them.

    Returns:
        (rgb, [((kind, variant), ground-truth box)], extent of a box) per frame.
    """
    out = []
    for seed in range(first_seed, first_seed + scenes):
        scenario = scenario_from_dict(_scene(seed))
        with World(scenario) as world:
            room = DEFAULT_HOUSE.resolve_room(scenario.placed[0].room)
            assert room is not None
            for x, y in (room.goal_xy_m, *room.corners_xy_m):
                for yaw in np.linspace(0, 2 * math.pi, 8, endpoint=False):
                    world.set_robot_pose(x, y, float(yaw))
                    world.step(1)
                    rgb, boxes = world.fruit_boxes()
                    intrinsics = world.robot.camera().intrinsics
                    scan = world.robot.scan()
                    visible = [((obj.kind, obj.variant), Box(*boxes[obj.index]))
                               for obj in scenario.placed if obj.index in boxes]
                    if visible:
                        out.append((rgb, visible, functools.partial(
                            _extent, fx=intrinsics.fx_px, fy=intrinsics.fy_px,
                            cx=intrinsics.cx_px, angles=scan.angles_rad,
                            ranges=scan.ranges_m)))
    return out


def _extent(box: Box, fx: float, fy: float, cx: float, angles: np.ndarray,
            ranges: np.ndarray) -> Extent | None:
    return box_extent(box, fx, fy, cx, angles, ranges)


def _auc(right: np.ndarray, wrong: np.ndarray) -> float | None:
    """ROC AUC: the chance that a right box outscores another one (ties count half)."""
    if len(right) == 0 or len(wrong) == 0:
        return None
    greater = (right[:, None] > wrong[None, :]).mean()
    ties = (right[:, None] == wrong[None, :]).mean()
    return float(greater + 0.5 * ties)


def _best_threshold(right: np.ndarray, wrong: np.ndarray) -> tuple[float, float]:
    """The threshold with the best F1 of "this box is the described fruit"."""
    best = (0.5, 0.0)
    for t in np.linspace(0.0, 0.95, 96):
        tp, fp = float((right >= t).sum()), float((wrong >= t).sum())
        fn = float((right < t).sum())
        f1 = 2 * tp / max(1.0, 2 * tp + fp + fn)
        if f1 > best[1]:
            best = (float(t), f1)
    return best


def _precise_threshold(right: np.ndarray, wrong: np.ndarray, precision: float
                       ) -> tuple[float, float]:
    """The lowest threshold whose precision reaches ``precision``, and its recall.

    A search scores dozens of frames per turn, so a per-box false positive rate compounds:
    the mission needs precision more than the per-box F1 optimum gives.
    """
    for t in np.linspace(0.0, 0.95, 96):
        tp, fp = float((right >= t).sum()), float((wrong >= t).sum())
        if tp and tp / (tp + fp) >= precision:
            return float(t), tp / len(right)
    return 1.0, 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4, help="seeded scenes to render")
    parser.add_argument("--first-seed", type=int, default=100,
                        help="seed of the first scene (the defaults were chosen on 100-103; "
                             "104 onwards checks them)")
    args = parser.parse_args()

    imaginer = shipped_imaginer()
    rng = np.random.default_rng(0)
    imagined = {key: imaginer.imagine(text, 4, np.random.default_rng(1), pool=IMAGINE_POOL)
                for key, text in DESCRIPTIONS.items()}
    colours = {key: imagined_colours(images) for key, images in imagined.items()}
    frames = rendered_frames(args.scenes, args.first_seed)

    # Recall before and after the colour filter, and false boxes removed.
    found = found_after = found_after_edges = targets = false_total = false_removed = 0
    timings, edge_timings = [], []
    size, size_right, size_right_kept, size_false, size_false_removed = SizePrior(), 0, 0, 0, 0
    for rgb, visible, extent_of in frames:
        boxes = propose_boxes(rgb)
        for key, truth in visible:
            t0 = time.perf_counter()
            mask = colour_mask(rgb, colours[key])  # once for both, as the matcher does
            kept = filter_by_colour(rgb, coloured_proposals(rgb, colours[key], mask=mask),
                                    colours[key], mask=mask)
            timings.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            edges_kept = filter_by_colour(rgb, propose_boxes(rgb), colours[key])
            edge_timings.append((time.perf_counter() - t0) * 1e3)
            targets += 1
            found += any(b.iou(truth) >= 0.5 for b in boxes)
            found_after += any(m.box.iou(truth) >= 0.5 for m in kept)
            found_after_edges += any(m.box.iou(truth) >= 0.5 for m in edges_kept)
            kept_boxes = {m.box for m in edges_kept}
            for m in edges_kept:
                admitted = size.admits(extent_of(m.box))
                if m.box.iou(truth) >= 0.5:
                    size_right, size_right_kept = size_right + 1, size_right_kept + admitted
                else:
                    size_false, size_false_removed = size_false + 1, size_false_removed + (
                        not admitted)
            false = [b for b in boxes if b.iou(truth) < 0.5]
            false_total += len(false)
            false_removed += sum(b not in kept_boxes for b in false)

    # The match score, from data: the box on the described fruit (IoU >= 0.5 with its ground
    # truth) against every other box that passes the colour and size filters.
    similarity = DeepSimilarity()
    references = {key: Imagined.from_images(images, similarity)
                  for key, images in imagined.items()}
    right_c, wrong_c = [], []
    for rgb, visible, extent_of in frames:
        for key, truth in visible:
            candidates = score_frame(rgb, references[key], extent_of=extent_of)
            for c in candidates:
                (right_c if c.box.iou(truth) >= 0.5 else wrong_c).append(c)

    def field(cands: list, name: str) -> np.ndarray:
        return np.array([getattr(c, name) for c in cands])

    right, wrong = field(right_c, "score"), field(wrong_c, "score")
    threshold, f1 = _best_threshold(right, wrong)
    strict = _precise_threshold(right, wrong, 0.9)
    chosen = IMAGINED_THRESHOLD
    tp, fp = int((right >= chosen).sum()), int((wrong >= chosen).sum())

    # Similarity speed: 16 crops of a frame against 4 imagined images.
    reference = similarity.features(imaginer.imagine("a fresh orange", 4, rng))
    rgb = frames[0][0]
    crops = [Box(int(x), int(y), 40, 40).crop(rgb)
             for x, y in zip(rng.integers(0, 280, 16), rng.integers(0, 200, 16), strict=True)]
    similarity.similarity_to_features(reference, crops)
    sim_ms = []
    for _ in range(15):
        t0 = time.perf_counter()
        similarity.similarity_to_features(reference, crops)
        sim_ms.append((time.perf_counter() - t0) * 1e3)

    # Tracker: the robot turns slowly with a fruit in view.
    scenario = scenario_from_dict(_scene(100))
    track_ms = []
    with World(scenario) as world:
        obj = scenario.placed[1]
        ox, oy = obj.x_m, obj.y_m
        room = DEFAULT_HOUSE.resolve_room(obj.room)
        assert room is not None
        gx, gy = room.goal_xy_m
        yaw0 = math.atan2(oy - gy, ox - gx)
        world.set_robot_pose(gx, gy, yaw0 - 0.2)
        world.step(1)
        rgb, boxes = world.fruit_boxes(min_pixels=1)
        if obj.index in boxes:
            tracker = Tracker()
            tracker.start(rgb, Box(*boxes[obj.index]))
            for _ in range(30):
                world.robot.drive(0.0, 0.3)
                world.step(24)
                frame = world.robot.camera().rgb
                t0 = time.perf_counter()
                tracker.update(frame)
                track_ms.append((time.perf_counter() - t0) * 1e3)

    accuracy, clips = speech_accuracy()
    issue_accuracy, _ = speech_accuracy(SPEECH_COMMANDS[:4])
    result = {
        "proposals_ms": round(statistics.median(timings), 2),
        "proposals_ms_edges_only": round(statistics.median(edge_timings), 2),
        "similarity_16_ms": round(statistics.median(sim_ms), 2),
        "tracker_ms": round(statistics.median(track_ms), 2) if track_ms else None,
        "speech_word_accuracy": round(accuracy, 4),
        "speech_clips": clips,
        "speech_word_accuracy_issue_commands": round(issue_accuracy, 4),
        "proposal_recall": round(found / targets, 4),
        "proposal_recall_after_colour": round(found_after / targets, 4),
        "proposal_recall_after_colour_edges_only": round(found_after_edges / targets, 4),
        "false_boxes_removed": round(false_removed / max(1, false_total), 4),
        "size_right_kept": round(size_right_kept / max(1, size_right), 4),
        "size_false_removed": round(size_false_removed / max(1, size_false), 4),
        "auc_deep": _rounded(_auc(field(right_c, "similarity"), field(wrong_c, "similarity"))),
        "auc_colour": _rounded(_auc(field(right_c, "colour_agreement"),
                                    field(wrong_c, "colour_agreement"))),
        "auc_score": _rounded(_auc(right, wrong)),
        "threshold": chosen,
        "precision_at_threshold": round(tp / max(1, tp + fp), 3),
        "recall_at_threshold": round(tp / max(1, len(right)), 3),
        "similarity_threshold": round(threshold, 3),
        "similarity_threshold_f1": round(f1, 3),
        "similarity_threshold_precision_0.9": round(strict[0], 3),
        "similarity_recall_at_precision_0.9": round(strict[1], 3),
        "similarity_right_median": round(float(np.median(right)), 3) if len(right) else None,
        "similarity_wrong_median": round(float(np.median(wrong)), 3) if len(wrong) else None,
        "frames": len(frames),
        "fruit_in_view": targets,
    }
    print(json.dumps(result))


def _rounded(x: float | None) -> float | None:
    return None if x is None else round(x, 3)


if __name__ == "__main__":
    main()
