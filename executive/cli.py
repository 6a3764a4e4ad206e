"""The `imagine` command line. ``main()`` parses arguments and calls functions tests call too.

Exit codes: 0 ok (fetch: fetched), 1 not found (fetch only), 2 bad input or usage,
3 failed. Errors are one line on stderr; ``--debug`` shows the traceback as well.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from executive.detectors import DETECTORS

EXIT_OK, EXIT_NOT_FOUND, EXIT_BAD_INPUT, EXIT_FAILED = 0, 1, 2, 3
EXIT_INTERRUPTED = 130  # the shell's code for a Ctrl-C
FIRST_MATCH_HELP = ("each search turn stops at its first match (the paper's Algorithm 2) "
                    "instead of turning the whole way and going back to the best one")
DELIVER_HELP = ("after reaching it, pick it up with the arm, carry it to the person (the "
                "scenario's [person] position, else the robot's start) and put it down there")


class UsageError(Exception):
    """Bad input from the user: exit code 2 with a one-line message."""


class _DefaultsFormatter(argparse.HelpFormatter):
    """Help that states each option's default, unless it has none or says it already."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (action.default not in (None, False, argparse.SUPPRESS) and "default" not in text
                and (action.option_strings or action.nargs in ("?", "*"))):
            text += " (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2, and states defaults."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _cmd_scene(args: argparse.Namespace) -> int:
    from executive.scene import describe_scenario, write_scene

    scenario = _house_scenario(args)
    if args.list:
        print("\n".join(describe_scenario(scenario)))
        return EXIT_OK
    if not args.out:
        raise UsageError("imagine scene: give --out DIR for the pictures, or --list")
    files = write_scene(scenario, Path(args.out))
    for path in (files.top_down, files.camera, files.lidar):
        print(path)
    return EXIT_OK


def _cmd_house(args: argparse.Namespace) -> int:
    from sim_world.house_file import write_house
    from sim_world.house_gen import describe, generate_house

    if args.seed < 0:
        raise UsageError(f"imagine house: --seed {args.seed}: give 0 or more")
    out = Path(args.out)
    if out.suffix != ".toml":
        raise UsageError(f"imagine house: --out {out} must name a .toml file")
    if out.exists() and not args.force:
        raise UsageError(f"imagine house: {out} exists; give --force to replace it")
    house = generate_house(args.seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_house(house, out)
    print(describe(house))
    print(f"house file: {out} (draw it: imagine scene --house {out} --out DIR)")
    return EXIT_OK


def _house_scenario(args: argparse.Namespace) -> Any:
    """The scenario of ``--scenario`` (default: the shipped one), in ``--house`` if given."""
    from sim_world.house_file import HouseError, load_house
    from sim_world.scenario import load_scenario

    if getattr(args, "house", None) is None:
        return load_scenario(args.scenario)
    try:
        house = load_house(args.house)
    except HouseError as e:
        raise UsageError(f"imagine {args.command}: --house: {e}") from e
    return load_scenario(args.scenario, house=house)


def _cmd_map(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from executive.mapping import build_map, write_map_picture

    out = Path(args.out)
    if out.suffix not in (".yaml", ".yml"):
        raise UsageError(f"imagine map: --out {out} must name a .yaml file (the .pgm goes "
                         "beside it)")
    scenario = _house_scenario(args)
    out.parent.mkdir(parents=True, exist_ok=True)
    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task("surveying the house", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        grid = build_map(scenario, progress=progress)
    grid.save(out)
    picture = write_map_picture(grid, out.with_suffix(".png"))
    print(out)
    print(out.with_suffix(".pgm"))
    print(picture)
    return EXIT_OK


def _progress_bar(description: str):  # type: ignore[no-untyped-def]
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeRemainingColumn(), TextColumn("{task.fields[status]}"),
                    console=Console(stderr=True), transient=False), description


def _cmd_dataset(args: argparse.Namespace) -> int:
    from sim_world.dataset import DatasetConfig, render_dataset

    try:
        config = DatasetConfig(per_class=args.per_class, seed=args.seed, size_px=args.size,
                               framing=args.framing, recoloured=args.recoloured,
                               tinged=args.tinged)
    except ValueError as e:
        raise UsageError(f"imagine dataset: {e}") from e
    out = Path(args.out)
    bar, label = _progress_bar("rendering")
    with bar:
        task = bar.add_task(label, total=config.images, status="")
        count = render_dataset(out, config, lambda done, total: bar.update(task, completed=done))
    print(f"{count} images and captions in {out}")
    return EXIT_OK


def _cmd_train(args: argparse.Namespace) -> int:
    from perception.gan_factorised_training import factorised_spec
    from perception.gan_models import GanSpec
    from perception.gan_training import TrainConfig, load_captioned_images, train
    from perception.imagination import shipped_tigan
    from perception.text_encoder import text_dim

    out = Path(args.out)
    if out.suffix != ".safetensors":
        raise UsageError(f"imagine train: --out {out} must end in .safetensors")
    try:
        shape_from = Path(args.shape_from) if args.shape_from else shipped_tigan()
        if args.model == "factorised":
            spec = factorised_spec(shape_from)
        else:
            spec = GanSpec(model=args.model, width=args.width, text_code=args.text_code,
                           text_dim=text_dim(args.text_code))
        config = TrainConfig(spec=spec, steps=args.steps, batch=args.batch, seed=args.seed,
                             bf16=not args.fp32, sample_every=args.sample_every,
                             checkpoint_every=args.sample_every, aux_weight=args.aux_weight,
                             augment_translation=0.125 if args.diffaugment else 0.0,
                             augment_cutout=0.25 if args.diffaugment else 0.0,
                             keep_exports=args.keep_exports, ema_decay=args.ema_decay,
                             hard_negatives=args.hard_negatives,
                             shape_from=shape_from if args.model == "factorised" else None)
    except ValueError as e:
        raise UsageError(f"imagine train: {e}") from e
    if args.aux_weight < 0:
        raise UsageError("imagine train: --aux-weight must be >= 0")
    if not 0 <= args.ema_decay < 1:
        raise UsageError("imagine train: --ema-decay must be in [0, 1) (0: no average)")
    if not 0 <= args.hard_negatives <= 1:
        raise UsageError("imagine train: --hard-negatives must be in [0, 1] (a share)")
    if args.steps < 1 or args.batch < 2:
        raise UsageError("imagine train: --steps must be >= 1 and --batch >= 2")
    data = load_captioned_images(Path(args.data))
    bar, label = _progress_bar(f"training {spec.model} x{spec.width}")
    with bar:
        task = bar.add_task(label, total=config.steps, status="")

        def report(step: int, total: int, losses: dict[str, float]) -> None:
            text = " ".join(f"{k} {v:.3f}" for k, v in losses.items())
            bar.update(task, completed=step, status=text)
            if not bar.console.is_terminal and step % 50 == 0:  # a log file sees lines
                bar.console.print(f"step {step}/{total} {text}")

        info = train(data, out, config, resume=Path(args.resume) if args.resume else None,
                     report=report)
    print(out)
    print(out.with_suffix(".json"))
    print(f"trained {info['steps']} steps in {info['train_minutes']} min")
    return EXIT_OK


def _cmd_picture(args: argparse.Namespace) -> int:
    import numpy as np
    from PIL import Image

    from executive.services import shipped_imaginer
    from perception.imagination import DescriptionError, Imaginer, check_description, grid

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise UsageError(f"imagine picture: --out {out} must end in .png")
    if not 1 <= args.n <= 64:
        raise UsageError(f"imagine picture: -n {args.n}: allowed 1..64")
    if not 1 <= args.scale <= 16:
        raise UsageError(f"imagine picture: --scale {args.scale}: allowed 1..16")
    if args.pool is not None and not args.n <= args.pool <= 64:
        raise UsageError(f"imagine picture: --pool {args.pool}: allowed {args.n}..64 (at "
                         f"least the -n {args.n} pictures kept)")
    try:
        text = check_description(args.description)
    except DescriptionError as e:
        raise UsageError(f"imagine picture: {e}") from e
    checkpoint = Path(args.checkpoint) if args.checkpoint else None
    imaginer = Imaginer(checkpoint) if args.as_drawn else shipped_imaginer(checkpoint)
    images = imaginer.imagine(text, args.n, np.random.default_rng(args.seed), pool=args.pool)
    out.parent.mkdir(parents=True, exist_ok=True)
    picture = Image.fromarray(grid(images, columns=min(8, args.n)))
    picture.resize((picture.width * args.scale, picture.height * args.scale),
                   Image.Resampling.NEAREST).save(out)
    print(out)
    return EXIT_OK


def _cmd_classifier(args: argparse.Namespace) -> int:
    from perception.fruit_classifier import train_classifier
    from perception.gan_training import load_captioned_images

    out = Path(args.out)
    if out.suffix != ".safetensors":
        raise UsageError(f"imagine classifier: --out {out} must end in .safetensors")
    if args.epochs < 1:
        raise UsageError("imagine classifier: --epochs must be >= 1")
    data = load_captioned_images(Path(args.data))
    bar, label = _progress_bar("training classifier")
    with bar:
        task = bar.add_task(label, total=args.epochs, status="")
        model = train_classifier(data, args.epochs, args.seed, report=lambda e, n, loss: (
            bar.update(task, completed=e, status=f"loss {loss:.3f}")), kinds=args.kinds)
    out.parent.mkdir(parents=True, exist_ok=True)
    sidecar = model.save(out)
    print(out)
    print(sidecar)
    print(f"held-out accuracy {model.info['held_out_accuracy']:.3f}")
    return EXIT_OK


def _cmd_hear(args: argparse.Namespace) -> int:
    from perception.speech import Transcriber
    from sim_world.house import DEFAULT_HOUSE

    print(Transcriber(DEFAULT_HOUSE.room_aliases).transcribe(Path(args.wav)))
    return EXIT_OK


def _cmd_parse(args: argparse.Namespace) -> int:
    import json

    from perception.command import parse_command
    from sim_world.house import DEFAULT_HOUSE

    command = parse_command(args.text, DEFAULT_HOUSE.room_aliases)
    print(json.dumps({"room": command.room, "description": command.description}))
    return EXIT_OK


def _cmd_fetch(args: argparse.Namespace) -> int:
    import json

    from rich.console import Console

    scenario, out = _fetch_input(args)
    console = Console(highlight=False, soft_wrap=True)
    console.print(f"imagine fetch: {scenario.command_text or scenario.command_audio} "
                  f"(scenario {scenario.name}, seed {scenario.seed}); run folder {out}")
    with console.status("loading the map…"):
        from executive.services import load_services

        # The models load in a thread: the robot drives to the room meanwhile.
        services = load_services(scenario.layout, audio=scenario.command_audio is not None,
                                 background=True)
        from executive.runner import FetchOptions, run_fetch
        from executive.tree import TreeConfig
    console.print("[green]✓[/] loaded the map; the models load while the robot drives")
    options = FetchOptions(scenario, out, snapshots=args.snapshots, unicode=args.unicode,
                           gui=args.gui, progress=True, view_port=args.view,
                           on_view=lambda url: console.print(f"web view: {url} (live)"),
                           tree=TreeConfig(detector=args.detector,
                                           whole_turn=not args.first_match,
                                           deliver=args.deliver))
    summary = run_fetch(options, services)
    if args.view is not None:
        console.print(f"the live view closed; see it again: imagine replay {out}")
    print(f"run folder: {out}")
    print(json.dumps(summary))
    return {"fetched": EXIT_OK, "delivered": EXIT_OK, "not_found": EXIT_NOT_FOUND,
            "out_of_reach": EXIT_NOT_FOUND}.get(summary["outcome"], EXIT_FAILED)


def _fetch_input(args: argparse.Namespace) -> tuple[Any, Path]:
    """The scenario with the command line's overrides, and the run folder; checked first."""
    import os

    from sim_world.scenario import load_scenario

    if args.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UsageError("imagine fetch: --gui needs a display and DISPLAY is not set; run "
                         "without --gui, or watch in a browser with --view PORT")
    if args.view is not None and not 0 <= args.view <= 65535:
        raise UsageError(f"imagine fetch: --view {args.view}: a port is 0 to 65535 (0: any "
                         "free one)")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"imagine fetch: --seed {args.seed}: a seed is 0 or more")
    scenario = load_scenario(args.scenario)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    if args.audio:
        scenario = dataclasses.replace(scenario, command_audio=Path(args.audio),
                                       command_text=None)
    elif args.text is not None:
        scenario = scenario.with_command(args.text)
    if scenario.command_text is None and scenario.command_audio is None:
        raise UsageError("imagine fetch: give a COMMAND, --audio WAV, or a scenario with one")
    _check_command(scenario)
    out = Path(args.out) if args.out else Path("runs") / f"fetch-{scenario.name}-{scenario.seed}"
    _clear_run_folder(out, args.force)
    return scenario, out


RUN_FILES = ("events.jsonl", "summary.json", "tree.json")
"""Files only a run folder holds: a folder with none of them is never cleared."""


def _clear_run_folder(out: Path, force: bool) -> None:
    """Refuse a folder that holds anything, unless ``force`` and it is a run folder."""
    import shutil

    if out.exists() and not out.is_dir():
        raise UsageError(f"imagine fetch: --out {out} is a file; give a folder")
    if not out.is_dir() or not any(out.iterdir()):
        return
    if not force:
        raise UsageError(f"imagine fetch: {out} already holds a run; give --force to clear it "
                         "first, or another --out")
    if not any((out / name).exists() for name in RUN_FILES):
        raise UsageError(f"imagine fetch: {out} is not empty and holds no run "
                         f"({', '.join(RUN_FILES)}); it is not cleared even with --force")
    shutil.rmtree(out)


def _check_command(scenario: Any) -> None:
    """Refuse a command the mission could not act on before any work starts."""
    from perception.command import CommandError, parse_command

    if scenario.command_audio is not None:
        from perception.speech import AudioError, read_wav

        try:
            read_wav(scenario.command_audio)
        except AudioError as e:
            raise UsageError(f"imagine fetch: --audio {e}") from e
        return
    try:
        parse_command(scenario.command_text, scenario.layout.room_aliases)
    except CommandError as e:
        raise UsageError(f"imagine fetch: {e}") from e


def _cmd_replay(args: argparse.Namespace) -> int:
    import threading

    from executive.view import replay_server

    if not 0 <= args.port <= 65535:
        raise UsageError(f"imagine replay: --port {args.port}: a port is 0 to 65535")
    try:
        server = replay_server(Path(args.run_dir), args.port)
    except ValueError as e:
        raise UsageError(f"imagine replay: {e}") from e
    print(f"replay of {args.run_dir}: {server.url} (Ctrl-C stops it)", flush=True)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return EXIT_OK


def _cmd_tree(args: argparse.Namespace) -> int:
    import py_trees

    from executive.tree import TreeConfig, create_root
    from sim_world.house import DEFAULT_HOUSE

    root = create_root(DEFAULT_HOUSE, TreeConfig(deliver=args.deliver))
    if args.format == "dot":
        print(py_trees.display.dot_tree(root).to_string())
    elif args.format == "unicode":
        from executive.snapshots import unicode_tree

        print(unicode_tree(root))
    else:
        print(py_trees.display.ascii_tree(root))
    return EXIT_OK


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import math

    from executive.evaluate import EvaluateOptions, EvaluationError, evaluate, plan_of

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"imagine evaluate: --workers {args.workers}: need 1 or more")
    if not (math.isfinite(args.timeout_s) and args.timeout_s > 0):
        raise UsageError(f"imagine evaluate: --timeout-s {args.timeout_s}: give a number of "
                         "seconds above 0")
    detectors = DETECTORS if args.detector == "both" else (args.detector,)
    options = EvaluateOptions(tuple(args.suites), Path(args.out), seeds=args.seeds,
                              seed_offset=args.seed_offset, workers=args.workers,
                              detectors=detectors, backend=args.backend,
                              address=args.address, timeout_s=args.timeout_s,
                              threshold=args.threshold, first_match=args.first_match,
                              imagine_pool=args.imagine_pool,
                              gancls=Path(args.gan_scores) if args.gan_scores else None,
                              data_dir=Path(args.data), resume=args.resume,
                              houses=args.houses, deliver=args.deliver)
    if options.gancls is not None and not options.gancls.is_file():
        raise UsageError(f"imagine evaluate: --gan-scores {options.gancls}: no such generator; "
                         "train one with `imagine train --model gancls`")
    if options.gancls is not None and not (options.data_dir / "captions.jsonl").is_file():
        raise UsageError(f"imagine evaluate: --data {options.data_dir}: no captions.jsonl; "
                         "render one with `imagine dataset`")
    try:
        runs = plan_of(options)
    except EvaluationError as e:
        raise UsageError(f"imagine evaluate: {e}") from e
    import signal

    stop = threading.Event()
    # A SIGTERM (kill, a job's time limit) stops as the first Ctrl-C does: rows kept.
    previous = {sig: signal.signal(sig, _first_interrupt_sets(stop))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    bar, label = _progress_bar("evaluating")
    try:
        with bar:
            task = bar.add_task(label, total=None, status="starting workers")

            def progress(done: int, total: int, row: dict[str, Any]) -> None:
                bar.update(task, completed=done, total=total,
                           status=f"{row['scenario']} s{row['seed']} {row['detector']}: "
                                  f"{row['outcome']}")

            rows = evaluate(options, progress, runs, stop=stop.is_set)
    except EvaluationError as e:
        raise UsageError(f"imagine evaluate: {e}") from e
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    out = Path(args.out)
    print(f"{len(rows)} runs; results: {out / 'results.csv'}; report: {out / 'report.md'}")
    _print_false_fetches(out)
    if stop.is_set():
        print(f"interrupted: {len(rows)} of {len(runs)} runs finished; the same command with "
              "--resume runs the rest")
        return EXIT_INTERRUPTED
    return EXIT_OK


def _print_false_fetches(out: Path) -> None:
    """The evaluation's runs that claimed a fetch ground truth denies, as a rate."""
    from executive.report import false_fetch, load_rows

    typed = load_rows(out) if (out / "results.csv").is_file() else []
    false = sum(map(false_fetch, typed))
    print(f"false fetch rate {false / max(1, len(typed)):.3f}: {false} runs claimed fetched "
          "without the commanded fruit in reach")


def _first_interrupt_sets(flag: threading.Event) -> Callable[[int, object], None]:
    """A handler of SIGINT and SIGTERM: the first signal sets ``flag``.

    A second Ctrl-C then interrupts at once, a second SIGTERM ends the process.
    """
    import signal

    def first(signum: int, frame: object) -> None:
        flag.set()
        signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT
                      else signal.SIG_DFL)

    return first


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of `imagine` and its sub-commands."""
    parser = _Parser(prog="imagine", description="A home-service robot that fetches what you "
                     "ask for by imagining it.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in (_add_fetch_parser, _add_replay_parser, _add_scene_parser, _add_map_parser,
                _add_house_parser, _add_hear_parser, _add_parse_parser, _add_picture_parser,
                _add_dataset_parser, _add_train_parser, _add_classifier_parser,
                _add_tree_parser, _add_evaluate_parser):
        add(sub)
    return parser


def _add_fetch_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("fetch", help="run the fetch mission in the simulator")
    p.add_argument("text", metavar="COMMAND", nargs="?",
                   help='e.g. "get me an apple from the hall"')
    p.add_argument("--scenario", help="scenario TOML (default: the shipped one)")
    p.add_argument("--audio", help="a WAV file of the spoken command")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--snapshots", choices=("final", "change", "every", "none"), default="final",
                   help="final: the path that ran, at the end; change: the whole tree "
                        "whenever a status changes; every: every tick")
    p.add_argument("--out", help="run folder (default: runs/fetch-SCENARIO-SEED); one that "
                   "already holds a run is refused unless --force")
    p.add_argument("--force", action="store_true", help="clear a run folder that already "
                   "holds a run before this one writes there")
    p.add_argument("--unicode", action="store_true", help="unicode tree snapshots")
    p.add_argument("--gui", action="store_true", help="open the pybullet GUI (needs a display)")
    p.add_argument("--view", type=int, metavar="PORT", help="serve a live web view of the run "
                   "on 127.0.0.1:PORT (0: any free port)")
    p.add_argument("--detector", choices=DETECTORS, default="imagination",
                   help="closed-set: the evaluation's baseline (a classifier of the training "
                        "classes, nothing imagined)")
    p.add_argument("--first-match", action="store_true", help=FIRST_MATCH_HELP)
    p.add_argument("--deliver", action="store_true", help=DELIVER_HELP)
    p.set_defaults(run=_cmd_fetch)


def _add_replay_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("replay", help="serve a finished run's web view, with a time slider")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (fetch's --out)")
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (0: any free one)")
    p.set_defaults(run=_cmd_replay)


def _add_scene_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("scene", help="top-down picture, camera frame and lidar plot")
    p.add_argument("--scenario", help="scenario TOML (default: the shipped one)")
    p.add_argument("--out", help="output folder (required unless --list)")
    p.add_argument("--house", help=HOUSE_HELP)
    p.add_argument("--list", action="store_true", help="print the rooms, the fruit and where "
                   "each lies, and the command; no pictures")
    p.set_defaults(run=_cmd_scene)


def _add_map_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("map", help="build the occupancy map (PGM + YAML)")
    p.add_argument("--scenario")
    p.add_argument("--house", help=HOUSE_HELP)
    p.add_argument("--out", required=True, help="FILE.yaml (FILE.pgm and a FILE.png preview "
                   "are written beside it)")
    p.set_defaults(run=_cmd_map)


HOUSE_HELP = ("a house file (imagine house writes one): the scenario plays there, its fruit at "
              "random in their rooms")


def _add_house_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("house", help="generate a plausible house file from a seed")
    p.add_argument("--seed", type=int, required=True, help="the same seed, the same house")
    p.add_argument("--out", required=True, help="FILE.toml")
    p.add_argument("--force", action="store_true", help="replace an existing file")
    p.set_defaults(run=_cmd_house)


def _add_hear_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("hear", help="speech to text")
    p.add_argument("wav", metavar="WAV")
    p.set_defaults(run=_cmd_hear)


def _add_parse_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("parse", help="split a command into room and description")
    p.add_argument("text", metavar="TEXT")
    p.set_defaults(run=_cmd_parse)


def _add_picture_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("picture", help="imagine a description as a grid of images")
    p.add_argument("description", metavar="DESCRIPTION")
    p.add_argument("-n", type=int, default=8, help="how many images (1..64)")
    p.add_argument("--out", required=True, help="FILE.png")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scale", type=int, default=2, help="pixel scale of the grid")
    p.add_argument("--pool", type=int, metavar="N", help="draw N and keep the -n that the "
                   "description's colour words, then the classifier, fit best, as a mission "
                   "does (default: keep every draw)")
    p.add_argument("--as-drawn", action="store_true", help="the generator's pictures as it "
                   "draws them: no classifier keeping the kind or ranking the pool, no hue "
                   "painted on the TI-GAN's")
    p.add_argument("--checkpoint", help="a generator .safetensors (default: the shipped one)")
    p.set_defaults(run=_cmd_picture)


def _add_dataset_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("dataset", help="render the training set (images/ + captions.jsonl)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--per-class", type=int, default=300, help="images per class")
    p.add_argument("--size", type=int, default=64, help="image side in pixels")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--framing", choices=("sphere", "projected", "elongated"), default="sphere",
                   help="sphere: the bounding sphere spans 45-85%% of the frame (the shipped "
                   "TI-GAN's data); projected: the fruit's picture does, so bananas are "
                   "framed as large as oranges; elongated: projected for bananas, sphere for "
                   "round fruit")
    p.add_argument("--recoloured", type=int, default=0, metavar="N",
                   help="also N images of each recoloured class (fresh fruit in colours the "
                   "world never gives their kind, e.g. a blue apple; never a held-out pair), "
                   "so that colour words are learned apart from kinds (default: 0, none)")
    p.add_argument("--tinged", type=int, default=0, metavar="N",
                   help="also N images of each tinged class (a banana with a greenish tinge, "
                   "an orange with a reddish tinge: a tinge word on a kind other than its "
                   "held-out one), labelled with their kind's fresh class (default: 0, none)")
    p.set_defaults(run=_cmd_dataset)


def _add_train_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("train", help="train a text-to-image GAN")
    p.add_argument("--data", default="runs/dataset", help="folder with images/ and "
                   "captions.jsonl (default: runs/dataset)")
    p.add_argument("--model", choices=("tigan", "gancls", "factorised"), default="tigan",
                   help="tigan: the paper's generator; gancls: Reed et al.'s baseline; "
                   "factorised: a trained TI-GAN (--shape-from) as the shape stage, and mask "
                   "and appearance stages learned from the renders")
    p.add_argument("--width", type=float, default=0.25, help="channel multiplier (factorised: "
                   "the --shape-from TI-GAN's)")
    p.add_argument("--shape-from", help="factorised: the sentence+colour TI-GAN export that "
                   "draws the shape (default: the shipped TI-GAN)")
    p.add_argument("--steps", type=int, default=3000,
                   help="optimiser steps (3000 took 42 min on a 2-core CPU)")
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--fp32", action="store_true", help="no bf16 autocast")
    p.add_argument("--aux-weight", type=float, default=1.0, help="weight of the TI-GAN "
                   "discriminator's auxiliary class losses (TAC-GAN; 0 turns them off)")
    p.add_argument("--ema-decay", type=float, default=0.999, help="the exported generator "
                   "is this moving average of the trained weights (0: the weights)")
    p.add_argument("--hard-negatives", type=float, default=0.5, help="share of the "
                   "discriminator's mismatched captions taken from the two classes whose "
                   "captions read most alike (0: any other class)")
    p.add_argument("--text-code", choices=("sentence", "sentence+colour"), default="sentence",
                   help="the TI-GAN's or GAN-CLS's text input: the description's sentence "
                   "embedding, or that and its colour words' embedding (factorised: "
                   "kind+colour, always)")
    p.add_argument("--keep-exports", action="store_true", help="keep every interval's "
                   "exported generator beside the samples (to choose one afterwards)")
    p.add_argument("--diffaugment", action="store_true", help="DiffAugment what the "
                   "discriminator sees: shifts of up to 1/8 and a 1/4 cut-out (no colour "
                   "changes)")
    p.add_argument("--sample-every", type=int, default=250, help="steps between sample grids "
                   "and checkpoints")
    p.add_argument("--resume", help="a FILE.state.safetensors to continue from")
    p.add_argument("--out", required=True, help="FILE.safetensors (generator) + FILE.json")
    p.set_defaults(run=_cmd_train)


def _add_classifier_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("classifier", help="train the closed-set fruit classifier")
    p.add_argument("--data", default="runs/dataset", help="folder with images/ and "
                   "captions.jsonl (default: runs/dataset)")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--kinds", action="store_true", help="a kind classifier: apple, banana or "
                   "orange from grey pictures, blind to colour (judges imagined fruit in "
                   "colours their kind never had)")
    p.add_argument("--out", required=True, help="FILE.safetensors + FILE.json")
    p.set_defaults(run=_cmd_classifier)


def _add_tree_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("tree", help="print the fetch tree (no simulator)")
    p.add_argument("--format", choices=("ascii", "unicode", "dot"), default="ascii")
    p.add_argument("--deliver", action="store_true", help="the tree of fetch --deliver")
    p.set_defaults(run=_cmd_tree)


def _add_evaluate_parser(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser("evaluate", help="run scenario suites and write a report")
    p.add_argument("suites", nargs="+", metavar="SUITE_OR_FILES",
                   help="shipped suites (standard, disambiguation, absent, faults, furniture, "
                        "deliver), folders of scenario files, or files")
    p.add_argument("--seeds", type=int, default=1, help="seeds per scenario (the file's "
                   "and the ones after it)")
    p.add_argument("--seed-offset", type=int, default=0, metavar="N",
                   help="add N to every scenario's seed (seeds the suites' tuning never saw)")
    p.add_argument("--houses", type=int, default=0, metavar="K",
                   help="also run every scenario in K generated houses (imagine house --seed "
                        "1000 and on), its fruit at random in their rooms, each house on seeds "
                        "of its own; reported apart")
    p.add_argument("--workers", type=int, help="worker processes (default: the cores)")
    p.add_argument("--detector", choices=(*DETECTORS, "both"),
                   default="both", help="which robot runs (default: both, side by side)")
    p.add_argument("--backend", choices=("process", "ray"), default="process")
    p.add_argument("--address", help="a Ray cluster's address (default: a local one)")
    p.add_argument("--timeout-s", type=float, default=600.0,
                   help="wall-clock limit of one run")
    p.add_argument("--threshold", type=float, help="the imagination robot's match threshold "
                   "(default: its own, 0.30)")
    p.add_argument("--first-match", action="store_true", help=FIRST_MATCH_HELP)
    p.add_argument("--deliver", action="store_true", help=DELIVER_HELP)
    p.add_argument("--imagine-pool", type=int, metavar="N", help="the imagination robot "
                   "draws N pictures and keeps the 4 its description's colour words fit best "
                   "(4: keeps every draw; default: the tree's)")
    p.add_argument("--gan-scores", metavar="GANCLS", help="also score the shipped generator "
                   "against this GAN-CLS generator (the paper's Table 2)")
    p.add_argument("--data", default="runs/dataset", help="captioned renders for the GAN "
                   "scores' real images (default: runs/dataset)")
    p.add_argument("--resume", action="store_true", help="go on with the evaluation in --out: "
                   "keep its results, rerun the runs that have none (an --out with results "
                   "is refused without it)")
    p.add_argument("--out", required=True, help="folder for results.csv, report.md, runs/")
    p.set_defaults(run=_cmd_evaluate)


def main(argv: Sequence[str] | None = None) -> int:
    """Run `imagine`; returns the exit code (the console script exits with it)."""
    from navigation.occupancy_grid import MapFormatError
    from perception.command import CommandError
    from perception.errors import CheckpointError, DatasetError
    from perception.speech import AudioError
    from sim_world.scenario import ScenarioError

    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(args_list)
        except SystemExit as e:  # --help, or argparse's own exit
            return int(e.code or 0)
        code: int = args.run(args)
        return code
    except (UsageError, ScenarioError, MapFormatError, DatasetError, CheckpointError,
            CommandError, AudioError) as e:
        _report(e, debug)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader closed the pipe (| head): nothing more to say
        _silence_stdout()
        return EXIT_OK
    except OSError as e:
        _report(f"imagine: {e.strerror or e}: {e.filename or ''}".rstrip(": "), debug, e)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("imagine: interrupted", file=sys.stderr)
        return EXIT_FAILED
    except Exception as e:  # a bug: still one line, the traceback only with --debug
        _report(f"imagine: failed: {type(e).__name__}: {e} (rerun with --debug for the "
                "traceback)", debug, e)
        return EXIT_FAILED


def console() -> None:
    """The `imagine` console script: :func:`main`, then exit without tearing down.

    By the time ``main`` returns every file it wrote is closed and its workers have ended;
    what is left is the interpreter freeing torch, pybullet, numba and every array one by
    one (over a second of a fetch; docs/experiment-log.md, "mission speed"), and any
    drawing in the background that a mission ended before it needed. Logging and the
    standard streams are flushed first.
    """
    import logging
    import os

    code = main()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (| head): nothing more to say
            pass
    os._exit(code)


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that flushing at exit does not raise again."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _report(message: object, debug: bool, exc: BaseException | None = None) -> None:
    if exc is None and isinstance(message, BaseException):
        exc = message
    if debug and exc is not None:
        traceback.print_exception(exc)
    print(" ".join(str(message).split()), file=sys.stderr)


if __name__ == "__main__":
    console()
