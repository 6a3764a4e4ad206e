"""Pick figures: the fetch tree's Pick subtree on random floor and table poses of each kind.

Each pick is :func:`executive.pick_trial.pick_trial`: one fruit in the default house (on the
kitchen floor, or near the edge of one of its tables), the robot standing where a reach would
leave it, the Pick subtree on the robot's own sensors; scored by ground truth (the cup holds
that fruit at the end). Seeds whose scene leaves no place to stand are skipped and counted.
Prints, as one JSON object on its last line:

- ``pick_success``: share of the picks that ended holding the fruit (and by kind and support);
- ``pick_wall_s`` / ``pick_sim_s``: medians of a pick's wall and simulated seconds, and
  ``pick_real_time_factor``, the median of simulated over wall seconds (timings are noisy:
  compare it, not the wall seconds, across machines);
- ``failures``: each failed pick's kind, support, seed and the subtree's reason.

    .venv/bin/python benchmarks/pick.py [--picks 100] [--first-seed 0]
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
from pathlib import Path

from rich.console import Console
from rich.progress import Progress

# benchmarks/sim_world.py would shadow the sim_world package: drop this folder from the path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.pick_trial import PickResult, pick_trial  # noqa: E402

KINDS = ("apple", "orange", "banana")
SUPPORTS = ("floor", "table")


def run_picks(picks: int, first_seed: int, progress: Progress) -> tuple[list[tuple[int,
                                                                                    PickResult]],
                                                                         int]:
    """``picks`` picks spread evenly over kinds and supports; (seed, result) and the skips."""
    combos = list(itertools.product(KINDS, SUPPORTS))
    task = progress.add_task("picks", total=picks)
    results: list[tuple[int, PickResult]] = []
    skipped = 0
    for i, (kind, support) in enumerate(combos):
        quota = picks // len(combos) + (1 if i < picks % len(combos) else 0)
        done = 0
        for seed in itertools.count(first_seed):
            if done == quota:
                break
            result = pick_trial(kind, support, seed)
            if result is None:
                skipped += 1
                continue
            results.append((seed, result))
            done += 1
            progress.advance(task)
    return results, skipped


def figures(results: list[tuple[int, PickResult]], skipped: int) -> dict[str, object]:
    """The JSON figures of the module docstring."""
    picked = [r for _, r in results]
    out: dict[str, object] = {
        "picks": len(picked), "skipped_seeds": skipped,
        "pick_success": round(sum(r.picked for r in picked) / len(picked), 3),
        "pick_wall_s": round(statistics.median(r.wall_s for r in picked), 3),
        "pick_sim_s": round(statistics.median(r.sim_s for r in picked), 2),
        "pick_real_time_factor": round(statistics.median(r.sim_s / r.wall_s for r in picked), 1),
    }
    for kind, support in itertools.product(KINDS, SUPPORTS):
        mine = [r for r in picked if (r.kind, r.support) == (kind, support)]
        if mine:
            out[f"pick_success_{kind}_{support}"] = round(sum(r.picked for r in mine)
                                                          / len(mine), 3)
    out["failures"] = [{"kind": r.kind, "support": r.support, "seed": seed,
                        "outcome": r.outcome} for seed, r in results if not r.picked]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--picks", type=int, default=100, help="how many picks (default 100)")
    parser.add_argument("--first-seed", type=int, default=0, help="the first scene's seed")
    args = parser.parse_args()
    if args.picks < 1 or args.first_seed < 0:
        print("error: --picks must be >= 1 and --first-seed >= 0", file=sys.stderr)
        raise SystemExit(2)
    with Progress(console=Console(stderr=True)) as progress:
        results, skipped = run_picks(args.picks, args.first_seed, progress)
    print(json.dumps(figures(results, skipped)))


if __name__ == "__main__":
    main()
