"""Stand-in jobs for the evaluation's worker pool (module level, so spawned workers find them)."""

import os
import signal
import time

from executive.evaluate import COLUMNS


def behave(spec):
    """Do what the scenario's file name says before its first "-": ok, slow, raise, crash,
    killed, hang, or real (the evaluation's own job, on that spec). A run that returns leaves
    a line in ``ran`` in its run folder; a killed one leaves ``killed`` beside its run folder,
    then dies as a SIGTERM kills."""
    what = spec.path.stem.split("-")[0]
    if what == "real":
        from executive.evaluate import run_one

        return run_one(spec)
    if what == "raise":
        raise RuntimeError("scripted failure")
    if what == "crash":
        os._exit(3)
    if what == "killed":
        (spec.out_dir.parent / "killed").touch()
        os._exit(128 + signal.SIGTERM)
    if what == "hang":
        time.sleep(60)
    if what == "slow":
        time.sleep(1.5)
    spec.out_dir.mkdir(parents=True, exist_ok=True)
    with (spec.out_dir / "ran").open("a") as f:
        f.write("ran\n")
    row = dict.fromkeys(COLUMNS)
    row.update({"suite": spec.suite, "scenario": spec.path.stem, "seed": spec.seed,
                "detector": spec.detector, "status": "ok", "outcome": "not_found",
                "reason": "ok", "target_reached": None, "run_dir": str(spec.out_dir)})
    return row, {"suite": spec.suite, "scenario": spec.path.stem, "seed": spec.seed,
                 "detector": spec.detector, "boxes": [[0.5, True]]}
