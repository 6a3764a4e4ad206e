"""Stand-in jobs for the evaluation's worker pool (module level, so spawned workers find them)."""

import os
import time


def behave(spec):
    """Do what the scenario's file name says: ok, raise, crash or hang."""
    what = spec.path.stem
    if what == "raise":
        raise RuntimeError("scripted failure")
    if what == "crash":
        os._exit(3)
    if what == "hang":
        time.sleep(60)
    row = {"suite": spec.suite, "scenario": what, "seed": spec.seed, "detector": spec.detector,
           "status": "ok", "outcome": "fetched", "reason": "ok", "run_dir": str(spec.out_dir)}
    return row, {"detector": spec.detector, "boxes": [[0.5, True]]}
