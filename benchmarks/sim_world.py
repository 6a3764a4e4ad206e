"""Simulator costs on this machine: camera render, lidar scan, one simulated second.

Prints, as one JSON object on its last line, medians in milliseconds:
``camera_320x240_ms`` (target <= 20), ``scan_181_ms`` (<= 1), ``physics_1s_ms`` (<= 30).
The camera is timed from every room goal and corner, looking six ways, in the default
scenario; physics is timed while the robot drives.

    .venv/bin/python benchmarks/sim_world.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

# This file's name is the package's: drop its folder from the path so the package imports.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from sim_world.scenario import load_scenario  # noqa: E402
from sim_world.world import World  # noqa: E402


def _ms(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="renders per pose")
    args = parser.parse_args()
    scenario = load_scenario()
    camera, scan, physics = [], [], []
    with World(scenario) as world:
        poses = [(x, y, yaw) for room in scenario.layout.rooms
                 for x, y in (room.goal_xy_m, *room.corners_xy_m)
                 for yaw in np.linspace(0, 2 * math.pi, 6, endpoint=False)]
        for x, y, yaw in poses:
            world.set_robot_pose(x, y, float(yaw))
            world.step(1)
            camera += _ms(world.robot.camera, args.repeats)
            scan += _ms(world.robot.scan, args.repeats)
        world.set_robot_pose(*scenario.layout.rooms[3].goal_xy_m, 0.0)
        for v, w in ((0.3, 0.0), (0.0, 1.0), (0.4, 0.4), (0.0, 0.0)) * 3:
            world.robot.drive(v, w)
            physics += _ms(lambda: world.step(world.config.physics_hz), 1)
    result = {
        "camera_320x240_ms": round(statistics.median(camera), 2),
        "scan_181_ms": round(statistics.median(scan), 3),
        "physics_1s_ms": round(statistics.median(physics), 2),
        "camera_renders": len(camera),
        "physics_seconds": len(physics),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
