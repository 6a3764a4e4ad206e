"""Whole missions as a user runs them: `imagine fetch` in a fresh process per scenario.

Runs the four standard scenarios (each under its file's seed) with each detector, one
process at a time, and prints, as one JSON object on its last line:
- ``real_time_factor``: the median over runs of simulated seconds over wall seconds, wall
  from just before the process is started until it has exited (imports, models, world and
  the run folder included);
- ``first_motion_wall_s``: the median wall seconds from process start to the first non-zero
  wheel command (the run's ``first_motion_unix_s``);
- ``search_tick_ms_p50`` / ``search_tick_ms_p95``: the medians over runs of the wall time per
  tick (tree, records and physics) while the search runs;
- the same four with the prefix ``closed_set_`` for the closed-set detector;
- ``runs``: per run, those figures and the outcome.

``--imagine`` names the command to run (default: this checkout's), so that another checkout
can be measured in the same session: ``--imagine "env PYTHONPATH=/tmp/base .venv/bin/python -m
executive.cli"`` (this venv's ``imagine`` script imports this checkout's entry point; each
command runs in the run folders' folder, so that no checkout's root is on its path first).
``--reference CMD`` measures a second command too, each scenario run by the two in turn (the
order swapped every other scenario), so that a machine whose speed drifts over the minutes
slows both alike; its figures come under ``reference``, with ``ratio``: ours over its, per
figure (over 1: ours is quicker in ``real_time_factor``, slower in the others).

    .venv/bin/python benchmarks/mission.py [--out DIR] [--imagine CMD] [--reference CMD]
        [--detector ...]
"""

from __future__ import annotations

import argparse
import json
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.progress import Progress

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "sim_world" / "scenarios" / "suites" / "standard").glob("*.toml"))


def run_one(imagine: list[str], scenario: Path, detector: str, out: Path) -> dict[str, object]:
    """One `imagine fetch` process; its figures from the wall clock and its summary."""
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    started = time.time()
    # Run from the run folder's parent: from a checkout's root, `python -m` would put that
    # checkout ahead of the command's PYTHONPATH and measure it instead.
    done = subprocess.run([*imagine, "fetch", "--scenario", str(scenario), "--detector",
                           detector, "--snapshots", "none", "--out", str(out), "--force"],
                          capture_output=True, text=True, check=False, cwd=out.parent)
    wall_s = time.time() - started
    if not (out / "summary.json").is_file():  # a mission that ends failed still writes one
        raise SystemExit(f"mission.py: {scenario.name} ({detector}) exited {done.returncode} "
                         f"with no summary: {done.stderr.strip().splitlines()[-1:]}")
    summary = json.loads((out / "summary.json").read_text())
    search = summary["phases"].get("Search", {})
    first = summary.get("first_motion_unix_s")
    return {"scenario": scenario.stem, "detector": detector, "outcome": summary["outcome"],
            "sim_s": summary["sim_time_s"], "wall_s": round(wall_s, 2),
            "real_time_factor": round(summary["sim_time_s"] / wall_s, 3),
            "first_motion_wall_s": None if first is None else round(first - started, 2),
            "search_tick_ms_p50": search.get("tick_ms_p50"),
            "search_tick_ms_p95": search.get("tick_ms_p95")}


def _median(runs: list[dict[str, object]], key: str) -> float | None:
    values = [float(r[key]) for r in runs if r.get(key) is not None]  # type: ignore[arg-type]
    return round(statistics.median(values), 3) if values else None


def figures_of(runs: list[dict[str, object]], detectors: list[str]) -> dict[str, object]:
    """The medians over each detector's runs, the closed-set's keys prefixed."""
    figures: dict[str, object] = {}
    for detector in detectors:
        prefix = "" if detector == "imagination" else "closed_set_"
        mine = [r for r in runs if r["detector"] == detector]
        for key in ("real_time_factor", "first_motion_wall_s", "search_tick_ms_p50",
                    "search_tick_ms_p95"):
            figures[prefix + key] = _median(mine, key)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None,
                        help="where the run folders go (default: a temporary folder)")
    parser.add_argument("--imagine", default=str(Path(sys.executable).with_name("imagine")),
                        help="the command that runs imagine (default: this checkout's)")
    parser.add_argument("--reference", default=None,
                        help="a second command, run in turn with the first on each scenario")
    parser.add_argument("--detector", choices=("imagination", "closed-set", "both"),
                        default="both")
    args = parser.parse_args()
    commands = {"ours": shlex.split(args.imagine)}
    if args.reference is not None:
        commands["reference"] = shlex.split(args.reference)
    detectors = ["imagination", "closed-set"] if args.detector == "both" else [args.detector]
    out = args.out or Path(tempfile.mkdtemp(prefix="mission-bench-"))
    runs: dict[str, list[dict[str, object]]] = {name: [] for name in commands}
    plan = [(d, s) for d in detectors for s in SCENARIOS]
    with Progress() as progress:
        task = progress.add_task("missions", total=len(plan) * len(commands))
        for i, (detector, scenario) in enumerate(plan):
            for name in sorted(commands, reverse=i % 2 == 1):
                folder = out / name / f"{scenario.stem}-{detector}"
                runs[name].append(run_one(commands[name], scenario, detector, folder))
                progress.advance(task)
    figures = figures_of(runs["ours"], detectors) | {"runs": runs["ours"]}
    if "reference" in runs:
        theirs = figures_of(runs["reference"], detectors)
        figures["reference"] = theirs | {"runs": runs["reference"]}
        figures["ratio"] = {key: round(float(value) / float(theirs[key]), 3)  # type: ignore[arg-type]
                            for key, value in figures.items()
                            if key in theirs and value is not None and theirs[key]}
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
