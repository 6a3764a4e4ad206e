"""`imagine evaluate`: scenario suites run in parallel, one row per run, and a report.

Every (scenario, seed, detector) is one run: the fetch mission in its own run folder, then a
detection probe for the ROC curve (at the room's stored goal the robot's camera looks in
twelve directions and every scored box is labelled, from the segmentation buffer, as the
commanded fruit or not; ground truth is used for this scoring only). Runs go to worker
processes (each loads the models once), or to Ray with ``--backend ray``. A run that raises,
crashes its process or passes the time limit is recorded as such and the others go on.
``results.csv`` and ``probe.jsonl`` grow a line per finished run, flushed at once, so an
interrupted evaluation keeps what it finished; an interrupt (``stop``) also takes the rows of
runs that finished meanwhile and writes the report, and ``--resume`` goes on from the rows
there, rerunning every run that has none.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import itertools
import json
import math
import multiprocessing
import os
import shutil
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import TYPE_CHECKING, Any

from executive.detectors import DETECTORS

if TYPE_CHECKING:
    from executive.tree import TreeConfig

SUITES_DIR = Path(__file__).resolve().parents[1] / "sim_world" / "scenarios" / "suites"
FETCH_PHASES = ("GoToRoom", "Search", "Timeout AlignAndApproach")
PHASE_COLUMNS = (*FETCH_PHASES, "Pick", "CarryTo", "HandOver")
"""The run summary's phases that get a column, as ``PHASE_KEYS`` names it."""
PHASE_KEYS = tuple(f"{p.split()[-1]}_sim_s" for p in PHASE_COLUMNS)
COLUMNS = ("suite", "scenario", "seed", "detector", "status", "outcome", "reason",
           "target_reached", "chosen_object", "chosen_variant", "expected_target",
           "expected_variant", "match_score", "wall_time_s", "sim_time_s", *PHASE_KEYS,
           "run_dir", "expected_outcome", "expected_reason", "collisions", "path_length_m",
           "shortest_path_m", "spl", "house", "target_reachable", "claimed_object",
           "deliver", "picked", "held_at_end", "delivered_object", "delivery_spl",
           "pose_error_max_m")
PROBE_HEADINGS = 12
HOUSE_SEEDS = 1000
"""The first seed of ``--houses``' generated houses (seeds no setting was chosen on)."""
Job = Callable[["RunSpec"], tuple[dict[str, Any], dict[str, Any]]]


class EvaluationError(ValueError):
    """Bad evaluation input (an unknown suite, a missing file)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of an evaluation.

    Attributes:
        suite: The suite it belongs to.
        path: Its scenario file.
        seed: The seed it runs under.
        detector: ``imagination`` or ``closed-set``.
        out_dir: Its run folder.
        threshold: The imagination robot's match threshold (None: its default).
        first_match: Each search turn stops at its first match (the paper's Algorithm 2)
            instead of turning the whole way and going back to the best.
        imagine_pool: Pictures the imagination robot draws to keep its four from (see
            executive.tree.TreeConfig; None: the tree's default).
        house_seed: Play the scenario in the house ``imagine house --seed`` generates from
            this seed, its fruit placed at random in their rooms (None: its own house).
        deliver: Pick the fruit up and bring it to the person (``fetch --deliver``).
    """

    suite: str
    path: Path
    seed: int
    detector: str
    out_dir: Path
    threshold: float | None = None
    first_match: bool = False
    imagine_pool: int | None = None
    house_seed: int | None = None
    deliver: bool = False


def shipped_suites() -> list[str]:
    """Names of the suites that ship with the package."""
    return sorted(p.name for p in SUITES_DIR.iterdir() if p.is_dir())


def resolve(items: Sequence[str]) -> list[tuple[str, Path]]:
    """(suite, scenario file) for each argument: a shipped suite's name, a folder, a file.

    Raises:
        EvaluationError: For anything that is none of those.
    """
    out: list[tuple[str, Path]] = []
    for item in items:
        path = Path(item)
        if item in shipped_suites() and not path.exists():
            path = SUITES_DIR / item
        if path.is_dir():
            files = sorted(path.glob("*.toml"))
            if not files:
                raise EvaluationError(f"{path}: no scenario files (*.toml) in it")
            out += [(path.name, f) for f in files]
        elif path.is_file() and path.suffix == ".toml":
            out.append((path.parent.name, path))
        else:
            raise EvaluationError(f"{item}: not a suite, folder or scenario file; shipped "
                                  f"suites: {', '.join(shipped_suites())}")
    return out


def plan(items: Sequence[str], seeds: int, detectors: Sequence[str], out_dir: Path,
         threshold: float | None = None, first_match: bool = False,
         seed_offset: int = 0, imagine_pool: int | None = None,
         houses: int = 0, deliver: bool = False) -> list[RunSpec]:
    """Every run of the evaluation, scenario files checked first (a bad one fails early).

    Each scenario runs under its file's seed plus ``seed_offset`` and the ``seeds - 1``
    seeds after it. An offset gives seeds that choosing settings on the suites never saw.
    With ``houses``, each scenario also runs in that many generated houses (seeds from
    ``HOUSE_SEEDS``, which no setting was chosen on), each house on seeds of its own: the
    i-th house (from 0) on the same ``seeds`` seeds moved on by ``i * seeds``, so that the
    houses do not all share one draw of the fruit (their variants' jitter, the imagined
    pictures) and the first house shares the shipped house's.
    """
    from executive.tree import TreeConfig
    from sim_world.scenario import load_scenario

    if seeds < 1:
        raise EvaluationError(f"--seeds {seeds}: need 1 or more")
    if not 0 <= houses <= 100:
        raise EvaluationError(f"--houses {houses}: allowed 0..100")
    if imagine_pool is not None:
        try:
            TreeConfig(imagine_pool=imagine_pool)
        except ValueError as e:
            raise EvaluationError(f"--imagine-pool {imagine_pool}: {e}") from e
    for d in detectors:
        if d not in DETECTORS:
            raise EvaluationError(f"detector {d!r}: allowed {', '.join(DETECTORS)}")
    runs = []
    for suite, path in resolve(items):
        scenario = load_scenario(path)
        if scenario.seed + seed_offset < 0:
            raise EvaluationError(f"--seed-offset {seed_offset}: {path}'s seed {scenario.seed} "
                                  "would become negative; give an offset of "
                                  f"{-scenario.seed} or more")
        # (house seed, how far its seeds move on); None is the scenario's own house.
        places = [(None, 0), *((HOUSE_SEEDS + i, i * seeds) for i in range(houses))]
        for k, (house, shift) in itertools.product(range(seeds), places):
            seed = scenario.seed + seed_offset + k + shift
            for detector in detectors:
                where = "" if house is None else f"-h{house}"
                name = f"{suite}/{path.stem}-s{seed}{where}-{detector}"
                runs.append(RunSpec(suite, path, seed, detector, out_dir / "runs" / name,
                                    threshold if detector == "imagination" else None,
                                    first_match, imagine_pool, house, deliver))
    if houses:
        _check_in_houses(runs)
    return runs


def _check_in_houses(runs: Sequence[RunSpec]) -> None:
    """Each scenario loads in each generated house (a table its fruit needs, for one)."""
    from sim_world.scenario import ScenarioError, load_scenario

    for spec in {(r.path, r.house_seed): r for r in runs if r.house_seed is not None}.values():
        try:
            load_scenario(spec.path, house=generated(spec.house_seed))
        except ScenarioError as e:
            raise EvaluationError(f"--houses: in generated house {spec.house_seed}: {e}") from e


@functools.lru_cache(maxsize=32)
def generated(seed: int) -> Any:
    """The house generated from a seed (once per process)."""
    from sim_world.house_gen import generate_house

    return generate_house(seed)


def run_one(spec: RunSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """The mission and the detection probe of one run: (results row, probe record)."""
    from executive.runner import FetchOptions, run_fetch
    from executive.tree import TreeConfig
    from perception.matcher import MatchConfig
    from sim_world.scenario import load_scenario

    house = None if spec.house_seed is None else generated(spec.house_seed)
    scenario = load_scenario(spec.path, house=house).with_seed(spec.seed)
    tree = TreeConfig(detector=spec.detector, match=MatchConfig(threshold=spec.threshold),
                      whole_turn=not spec.first_match, deliver=spec.deliver)
    if spec.imagine_pool is not None:
        tree = dataclasses.replace(tree, imagine_pool=spec.imagine_pool)
    summary = run_fetch(FetchOptions(scenario, spec.out_dir, snapshots="none", tree=tree),
                        echo=lambda _: None)
    placed = scenario.placed

    def variant(index: int | None) -> str | None:
        return None if index is None else f"{placed[index].variant} {placed[index].kind}"

    phases = summary.get("phases", {})
    row = {
        "suite": spec.suite, "scenario": spec.path.stem, "seed": spec.seed,
        "detector": spec.detector, "status": "ok", "outcome": summary["outcome"],
        "reason": summary["reason"], "target_reached": summary["target_reached"],
        "chosen_object": summary["chosen_object"],
        "chosen_variant": variant(summary["chosen_object"]),
        "expected_target": summary["expected_target"],
        "expected_variant": variant(summary["expected_target"]),
        "match_score": summary["match_score"], "wall_time_s": summary["wall_time_s"],
        "sim_time_s": summary["sim_time_s"],
        **{key: phases.get(p, {}).get("sim_s") for p, key in zip(PHASE_COLUMNS, PHASE_KEYS,
                                                                     strict=True)},
        "run_dir": str(spec.out_dir),
        "expected_outcome": scenario.expect_outcome, "expected_reason": scenario.expect_reason,
        **{key: summary.get(key) for key in ("collisions", "path_length_m", "shortest_path_m",
                                             "spl", "target_reachable", "claimed_object",
                                             "picked", "held_at_end", "delivered_object",
                                             "delivery_spl", "pose_error_max_m")},
        "house": scenario.layout.name, "deliver": spec.deliver,
    }
    probe = {"suite": spec.suite, "scenario": spec.path.stem, "seed": spec.seed,
             "detector": spec.detector, "house": scenario.layout.name,
             "boxes": detection_probe(scenario, tree)}
    return row, probe


def detection_probe(scenario: Any, tree: TreeConfig) -> list[tuple[float, bool]]:
    """(score, is the commanded fruit) of every scored box seen from the room's goal.

    The robot stands at the stored goal and looks in :data:`PROBE_HEADINGS` directions; the
    boxes are scored as the search of a tree of these settings (an
    executive.tree.TreeConfig) scores them (the same reference, the same filters), and
    a box is the commanded fruit when it overlaps its ground-truth box with IoU 0.5 or more.
    """
    import numpy as np

    from executive.services import load_services
    from perception.closed_set import ClosedSet
    from perception.command import parse_command
    from perception.geometry import extents_in
    from perception.matcher import Imagined, Reference, score_frame
    from perception.proposals import Box
    from sim_world.world import World

    detector = tree.detector
    services = load_services(scenario.layout)
    command = parse_command(scenario.command_text or "", scenario.layout.room_aliases)
    reference: Reference
    if detector == "closed-set":
        assert services.classifier is not None
        reference = ClosedSet(services.classifier, command.kind)
    else:
        images = services.imaginer.imagine(command.description, tree.imagined,
                                           np.random.default_rng([scenario.seed, 302]),
                                           pool=tree.imagine_pool)
        reference = Imagined.from_images(images, services.similarity)
    room = scenario.layout.resolve_room(command.room)
    assert room is not None  # parse_command only returns the layout's rooms
    expected = scenario.expect_target
    target = expected if expected is not None and expected >= 0 else None
    out = []
    with World(scenario) as world:
        x, y = room.goal_xy_m
        for k in range(PROBE_HEADINGS):
            world.set_robot_pose(x, y, k * math.tau / PROBE_HEADINGS)
            world.step(1)
            rgb, boxes = world.fruit_boxes()
            intrinsics = world.robot.render()[1]
            truth = Box(*boxes[target]) if target is not None and target in boxes else None
            for c in score_frame(rgb, reference, extent_of=extents_in(intrinsics,
                                                                      world.robot.scan())):
                out.append((round(c.score, 4), truth is not None and c.box.iou(truth) >= 0.5))
    return out


def _failed_row(spec: RunSpec, status: str, reason: str) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(suite=spec.suite, scenario=spec.path.stem, seed=spec.seed,
               detector=spec.detector, status=status, outcome="failed", reason=reason,
               run_dir=str(spec.out_dir))
    return row


def _worker(conn: Connection, job: Job) -> None:
    """A worker process: runs specs it is sent until it is sent None.

    It ignores Ctrl-C, which reaches the whole process group: the parent decides what an
    interrupt stops, and takes the results already sent. With the parent gone (killed), it
    ends quietly when it next talks to it.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        while (spec := conn.recv()) is not None:
            result: tuple[str, object]
            try:
                result = ("done", job(spec))
            except Exception as e:  # a run's error is recorded, the worker goes on
                result = ("error", f"{type(e).__name__}: {e}"[:300])
            conn.send(result)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        return


@dataclass
class _Slot:
    process: multiprocessing.process.BaseProcess
    conn: Connection
    spec: RunSpec | None = None
    started: float = 0.0


def run_processes(runs: Sequence[RunSpec], workers: int, timeout_s: float, job: Job = run_one,
                  stop: Callable[[], bool] = lambda: False
                  ) -> Iterator[tuple[dict[str, Any], dict[str, Any] | None]]:
    """Run in worker processes; yields (row, probe or None) as runs finish.

    A worker whose run raises reports it; one that dies (a crash) or runs past ``timeout_s``
    is recorded, replaced, and the others go on.

    Args:
        runs: The runs.
        workers: Worker processes.
        timeout_s: Wall-clock limit of one run.
        job: What a worker does with a run (a module-level function: it is sent to the
            workers by name).
        stop: Asked every second; once true, the results already sent are yielded and the
            runs still going are dropped (they have no row, so a resume reruns them).
    """
    ctx = multiprocessing.get_context("spawn")  # no fork after torch and pybullet threads
    pending = list(runs)[::-1]
    slots = [_start_slot(ctx, job) for _ in range(max(1, min(workers, len(runs))))]
    try:
        while pending or any(s.spec for s in slots):
            if stop():
                yield from _sent_already(slots)
                return
            _dispatch(slots, pending)
            busy = [s for s in slots if s.spec is not None]
            ready = wait([s.conn for s in busy], timeout=1.0)
            for i, slot in enumerate(slots):
                spec = slot.spec
                if spec is None:
                    continue
                outcome = _outcome(slot, ready, timeout_s)
                if outcome is None:
                    continue
                kind, payload = outcome
                if kind == "done":
                    slot.spec = None
                    yield payload[0], payload[1]
                    continue
                if kind == "error":
                    slot.spec = None
                    yield _failed_row(spec, "error", payload), None
                    continue
                slot.process.kill()
                slot.process.join()
                if stop():  # killed with the parent (a SIGTERM to the group): no row
                    slot.spec = None
                    continue
                slots[i] = _start_slot(ctx, job)
                yield _failed_row(spec, kind, payload), None
    finally:
        _shut_down(slots)


def _sent_already(slots: list[_Slot]) -> Iterator[tuple[dict[str, Any], dict[str, Any] | None]]:
    """The results busy workers have sent or send within a moment (at an interrupt)."""
    for slot in slots:
        if slot.spec is None or not slot.conn.poll(0.2):
            continue
        outcome = _outcome(slot, [slot.conn], math.inf)
        assert outcome is not None  # its pipe was ready
        kind, payload = outcome
        if kind == "done":
            yield payload[0], payload[1]
        elif kind == "error":
            yield _failed_row(slot.spec, "error", payload), None
        slot.spec = None


def _start_slot(ctx: multiprocessing.context.SpawnContext, job: Job) -> _Slot:
    """A fresh worker process and the parent's end of its pipe."""
    parent, child = ctx.Pipe()
    process = ctx.Process(target=_worker, args=(child, job), daemon=True)
    process.start()
    child.close()
    return _Slot(process, parent)


def _dispatch(slots: list[_Slot], pending: list[RunSpec]) -> None:
    """Send the next pending runs to the idle workers."""
    for slot in slots:
        if slot.spec is None and pending:
            slot.spec, slot.started = pending.pop(), time.monotonic()
            slot.conn.send(slot.spec)


def _outcome(slot: _Slot, ready: Sequence[object], timeout_s: float) -> tuple[str, Any] | None:
    """What became of a busy worker's run: (kind, payload), or None while it still runs.

    The kind is ``done`` (payload: the job's result), ``error`` (payload: the message), or
    ``crashed`` or ``timeout`` (payload: the reason; the worker is to be replaced).
    """
    if slot.conn in ready:
        try:
            kind, payload = slot.conn.recv()
        except (EOFError, OSError):
            slot.process.join(timeout=5)
            return "crashed", f"the worker process died (exit code {slot.process.exitcode})"
        return kind, payload
    if not slot.process.is_alive():
        return "crashed", f"the worker process died (exit code {slot.process.exitcode})"
    if time.monotonic() - slot.started > timeout_s:
        return "timeout", f"no result after {timeout_s:.0f} s wall"
    return None


def _shut_down(slots: list[_Slot]) -> None:
    """Tell every worker to stop, and kill the ones that do not."""
    for slot in slots:
        try:
            slot.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        slot.process.join(timeout=5)
        if slot.process.is_alive():
            slot.process.kill()


def run_ray(runs: Sequence[RunSpec], address: str | None, timeout_s: float, job: Job = run_one
            ) -> Iterator[tuple[dict[str, Any], dict[str, Any] | None]]:
    """Run on Ray (a local cluster, or the one at ``address``); yields as runs finish.

    Each run is a Ray task (one CPU); a task that raises, whose worker dies, or that passes
    ``timeout_s`` is recorded as such. Every node needs this package installed.
    """
    try:
        import ray
    except ImportError as e:
        raise EvaluationError("--backend ray needs Ray: pip install 'robot-can-imagine[ray]'"
                              ) from e
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False,
             include_dashboard=False)
    remote = ray.remote(max_retries=0)(job)
    futures = {remote.remote(spec): (spec, time.monotonic()) for spec in runs}
    try:
        while futures:
            done, _ = ray.wait(list(futures), num_returns=1, timeout=1.0)
            for ref in done:
                spec, _ = futures.pop(ref)
                try:
                    row, probe = ray.get(ref)
                except ray.exceptions.WorkerCrashedError:
                    yield _failed_row(spec, "crashed", "the Ray worker died"), None
                except ray.exceptions.RayTaskError as e:
                    cause = e.cause if hasattr(e, "cause") else e
                    yield _failed_row(spec, "error", f"{type(cause).__name__}: {cause}"[:300]
                                      ), None
                else:
                    yield row, probe
            now = time.monotonic()
            for ref, (spec, started) in list(futures.items()):
                if now - started > timeout_s:
                    ray.cancel(ref, force=True)
                    futures.pop(ref)
                    yield _failed_row(spec, "timeout", f"no result after {timeout_s:.0f} s "
                                      "wall"), None
    finally:
        if address is None:
            ray.shutdown()


@dataclass(frozen=True)
class EvaluateOptions:
    """An evaluation.

    Attributes:
        items: Suites, folders or scenario files.
        out_dir: Where results, report and run folders go.
        seeds: Seeds per scenario.
        seed_offset: Added to every scenario file's seed (see :func:`plan`).
        workers: Worker processes (default: the number of cores).
        detectors: Which detectors run.
        backend: ``process`` or ``ray``.
        address: A Ray cluster's address (None: start a local one).
        timeout_s: Wall-clock limit of one run.
        threshold: The imagination robot's match threshold (None: its default).
        first_match: Search turns stop at their first match (see :class:`RunSpec`).
        imagine_pool: Pictures the imagination robot draws (see :class:`RunSpec`).
        gancls: A GAN-CLS generator to score against the shipped generator (the paper's
            Table 2), or None to skip the GAN scores.
        data_dir: The captioned renders the GAN scores' real images come from.
        resume: Go on with the evaluation in ``out_dir``: keep its rows, run the rest.
        houses: Every run also in this many generated houses (see :func:`plan`).
        deliver: Every run picks the fruit up and brings it to the person.
    """

    items: tuple[str, ...]
    out_dir: Path
    seeds: int = 1
    seed_offset: int = 0
    workers: int | None = None
    detectors: tuple[str, ...] = DETECTORS
    backend: str = "process"
    address: str | None = None
    timeout_s: float = 600.0
    threshold: float | None = None
    first_match: bool = False
    imagine_pool: int | None = None
    gancls: Path | None = None
    data_dir: Path = Path("runs/dataset")
    resume: bool = False
    houses: int = 0
    deliver: bool = False


def plan_of(options: EvaluateOptions) -> list[RunSpec]:
    """The runs of an evaluation (checks its input, and its ``out_dir``; see :func:`plan`).

    Raises:
        EvaluationError: Bad input; an ``out_dir`` that holds results, without ``resume``;
            with it, one that holds another plan's.
    """
    runs = plan(options.items, options.seeds, options.detectors, options.out_dir,
                options.threshold, options.first_match, options.seed_offset,
                options.imagine_pool, options.houses, options.deliver)
    out = options.out_dir
    done = _rows_in(out)
    if done and not options.resume:
        raise EvaluationError(f"--out {out} holds the results of {len(done)} runs; give "
                              "--resume to go on with them, or another --out")
    planned = out / "plan.json"
    if options.resume and planned.is_file() and json.loads(planned.read_text()) != _plan_json(
            runs):
        raise EvaluationError(f"--resume: {planned} plans other runs; resume with the suites, "
                              "seeds and options it was started with")
    return runs


def _plan_json(runs: Sequence[RunSpec]) -> list[dict[str, Any]]:
    return [{**asdict(r), "path": str(r.path), "out_dir": str(r.out_dir)} for r in runs]


def _rows_in(out_dir: Path) -> list[dict[str, str]]:
    """The complete rows of ``out_dir/results.csv`` (none if it has none)."""
    path = out_dir / "results.csv"
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [row for row in csv.DictReader(f) if row.get("run_dir")]


def _probe_key(record: dict[str, Any]) -> tuple[str, ...]:
    values = (record.get(k) for k in ("suite", "scenario", "seed", "detector", "house"))
    return tuple("" if v in (None, "", "None") else str(v) for v in values)


def _keep_finished(out_dir: Path, runs: Sequence[RunSpec]) -> list[dict[str, str]]:
    """For a resume: the rows of planned runs kept, and everything else of the old run cleared.

    ``results.csv`` and ``probe.jsonl`` are rewritten with only the finished runs' lines
    (written whole, then renamed); the folders of runs with no row are removed.
    """
    planned = {str(r.out_dir) for r in runs}
    done = {row["run_dir"]: row for row in _rows_in(out_dir) if row["run_dir"] in planned}
    rows = list(done.values())
    keys = {_probe_key(row) for row in rows}
    probe_path = out_dir / "probe.jsonl"
    probes = [line for line in (probe_path.read_text().splitlines() if probe_path.is_file()
                                else []) if line.strip() and _probe_key(json.loads(line)) in keys]
    _write_whole(out_dir / "results.csv", _csv_text(rows))
    _write_whole(probe_path, "".join(line + "\n" for line in probes))
    for run in runs:
        if str(run.out_dir) not in done and run.out_dir.is_dir():
            shutil.rmtree(run.out_dir)
    return rows


def _csv_text(rows: Sequence[dict[str, Any]]) -> str:
    import io

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()


def _write_whole(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def evaluate(options: EvaluateOptions,
             progress: Callable[[int, int, dict[str, Any]], None] | None = None,
             runs: Sequence[RunSpec] | None = None, job: Job = run_one,
             stop: Callable[[], bool] = lambda: False) -> list[dict[str, Any]]:
    """Run the evaluation, write results.csv, probe.jsonl and the report; returns the rows.

    Args:
        options: The evaluation.
        progress: Called with (finished, total, row) as runs finish.
        runs: Its runs, if planned already (:func:`plan_of`).
        job: What is done with each run (a stand-in in tests).
        stop: Asked as runs go; once true, the evaluation ends with the rows it has and
            writes the report of them (an interrupt).
    """
    from executive.report import write_report

    runs = list(runs) if runs is not None else plan_of(options)
    options.out_dir.mkdir(parents=True, exist_ok=True)
    _write_whole(options.out_dir / "plan.json", json.dumps(_plan_json(runs), indent=1) + "\n")
    rows: list[dict[str, Any]] = (_keep_finished(options.out_dir, runs) if options.resume
                                  else [])
    finished = {row["run_dir"] for row in rows}
    todo = [r for r in runs if str(r.out_dir) not in finished]
    workers = options.workers or os.cpu_count() or 1
    if options.backend == "process":
        stream = run_processes(todo, workers, options.timeout_s, job, stop)
    elif options.backend == "ray":
        stream = run_ray(todo, options.address, options.timeout_s, job)
    else:
        raise EvaluationError(f"--backend {options.backend}: allowed process, ray")
    mode = "a" if rows else "w"
    with (options.out_dir / "results.csv").open(mode, newline="") as results, \
            (options.out_dir / "probe.jsonl").open(mode) as probes:
        writer = csv.DictWriter(results, fieldnames=COLUMNS, extrasaction="ignore")
        if not rows:
            writer.writeheader()
        results.flush()
        for row, probe in stream:
            rows.append(row)
            writer.writerow(row)
            results.flush()
            if probe is not None:
                probes.write(json.dumps(probe) + "\n")
                probes.flush()
            if progress is not None:
                progress(len(rows), len(runs), row)
            if stop() and options.backend == "ray":
                break
    if options.gancls is not None and not stop():
        write_gan_scores(options.out_dir, options.gancls, options.data_dir)
    write_report(options.out_dir)
    return rows


def write_gan_scores(out_dir: Path, gancls: Path, data_dir: Path) -> Path:
    """The paper's Table 2 with our backbones, to ``gan_scores.json`` (the report reads it)."""
    from executive.services import shipped_classifier
    from perception.gan_scores import gan_scores
    from sim_world.dataset import heldout_caption_set

    scores = gan_scores({"shipped generator": None, "GAN-CLS": gancls}, heldout_caption_set(),
                        data_dir, shipped_classifier())
    path = out_dir / "gan_scores.json"
    path.write_text(json.dumps(scores, indent=2) + "\n")
    return path

