"""Navigation figures on this machine, all measured in one run.

Prints, as one JSON object on its last line:
- ``astar_ms``, ``pyastar2d_ms``, ``networkx_ms``: median query time over random start/goal
  pairs on the house's inflated grid (5 cm cells), all three on pyastar2d's cost model
  (moving into a cell costs its weight, diagonals included) so that their costs can be
  compared, which the script asserts; ``astar_vs_pyastar2d`` is the ratio of medians.
  ``astar_octile_ms`` is our planner in its default (octile, no corner cutting) mode.
- ``smoothed_vs_anyangle``: the median (and ``..._max``) over those pairs of the smoothed
  path's length over the shortest any-angle length in the same free space.
- ``pf_update_ms``: median measurement update, 2000 particles, 60 beams, during the tour.
- ``tour_rms_position_m``, ``tour_rms_heading_deg``: localisation error against ground
  truth while driving from the default start through all four rooms.
- ``kidnap_recovery_s``: after moving the robot 3 m or more without telling the filter,
  simulated seconds until the error stays under 20 cm and 0.2 rad (median over seeds; the
  worst is ``kidnap_recovery_max_s``).
- ``global_convergence_s``: the same from a uniform global initialisation.
- ``blocked_view_lost``: of the scenes where a box the map lacks stands 0.5 m before the
  robot (each room's stored goal, facing east and west), the share where the estimate went
  over 0.5 m from the truth while the robot stood 3 s and then turned once in place (the
  evaluations' "lost" runs, reproduced; ``blocked_view_error_max_m`` is the worst, and
  ``clear_view_error_max_m`` the worst of the same scenes without the box).

    .venv/bin/python benchmarks/navigation.py [--pairs N] [--seeds N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import networkx as nx
import numpy as np
import pyastar2d

# This file's name is the package's: drop its folder from the path so the package imports.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent.resolve()]

from executive.mapping import cached_house_map  # noqa: E402
from executive.navigate import drive_to, localise_tick  # noqa: E402
from navigation.astar import GridPlanner  # noqa: E402
from navigation.occupancy_grid import OccupancyGrid  # noqa: E402
from navigation.smoothing import shortest_any_angle, smooth  # noqa: E402
from navigation.stack import NavigationStack  # noqa: E402
from sim_world.scenario import ObstacleSpec, Scenario, load_scenario  # noqa: E402
from sim_world.world import World  # noqa: E402

KIDNAP_POSES = [((7.0, 2.0, 1.0), (2.5, 5.8, -2.0)), ((3.2, 5.8, 0.5), (7.5, 2.0, 2.5)),
                ((7.5, 5.2, -1.0), (2.5, 2.0, 0.0))]


def _chebyshev(p, q):
    return max(abs(p[0] - q[0]), abs(p[1] - q[1]))


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, (time.perf_counter() - t0) * 1e3


def planner_figures(stack: NavigationStack, pairs: int, rng: np.random.Generator) -> dict:
    costmap = stack.costmap
    weights = costmap.weights(3.0)
    # Pairs where both ends keep the smoothing clearance, so that the any-angle reference
    # exists (A* itself may start anywhere traversable).
    free = np.argwhere(stack.smooth_free)
    compat = GridPlanner(weights, diagonal_cost=1.0, corner_cutting=True)
    octile = stack.planner.grid
    graph = nx.grid_2d_graph(*weights.shape)
    graph.add_edges_from(((r, c), (r + 1, c + d)) for r in range(weights.shape[0] - 1)
                         for c in range(weights.shape[1]) for d in (-1, 1)
                         if 0 <= c + d < weights.shape[1])
    digraph = graph.to_directed()
    blocked = [n for n in digraph if not np.isfinite(weights[n])]
    digraph.remove_nodes_from(blocked)
    for u, v in digraph.edges:
        digraph.edges[u, v]["w"] = float(weights[v])
    ours, theirs, nxs, octs, ratios, smooth_ms = [], [], [], [], [], []
    compat.plan(tuple(free[0]), tuple(free[1]))  # compile (or load the numba cache)
    for _ in range(pairs):
        a, b = (tuple(int(v) for v in free[i]) for i in rng.integers(len(free), size=2))
        best_ours, best_theirs = math.inf, math.inf
        for _ in range(3):
            found, ms = _timed(lambda a=a, b=b: compat.plan(a, b))
            best_ours = min(best_ours, ms)
            path, ms = _timed(lambda a=a, b=b: pyastar2d.astar_path(weights, a, b,
                                                                    allow_diagonal=True))
            best_theirs = min(best_theirs, ms)
        ours.append(best_ours)
        theirs.append(best_theirs)
        their_cost = float(weights[path[1:, 0], path[1:, 1]].astype(np.float64).sum())
        assert found is not None and abs(found[1] - their_cost) <= 1e-3 * their_cost, (
            found, their_cost)
        nx_path, ms = _timed(lambda a=a, b=b: nx.astar_path(digraph, a, b, heuristic=_chebyshev,
                                                             weight="w"))
        nxs.append(ms)
        nx_cost = sum(float(weights[n]) for n in nx_path[1:])
        assert abs(nx_cost - their_cost) <= 1e-3 * their_cost, (nx_cost, their_cost)
        raw, ms = _timed(lambda a=a, b=b: octile.plan(a, b))
        octs.append(ms)
        smoothed, ms = _timed(lambda raw=raw: smooth(raw[0], stack.smooth_free, stack.corners))
        smooth_ms.append(ms)
        length = float(np.linalg.norm(np.diff(smoothed.astype(float), axis=0), axis=1).sum())
        reference = shortest_any_angle(stack.smooth_free, a, b)
        assert reference is not None
        ratios.append(length / reference[1] if reference[1] > 0 else 1.0)
    return {
        "astar_ms": round(statistics.median(ours), 3),
        "pyastar2d_ms": round(statistics.median(theirs), 3),
        "networkx_ms": round(statistics.median(nxs), 2),
        "astar_vs_pyastar2d": round(statistics.median(ours) / statistics.median(theirs), 3),
        "astar_octile_ms": round(statistics.median(octs), 3),
        "smoothed_vs_anyangle": round(statistics.median(ratios), 4),
        "smoothed_vs_anyangle_max": round(max(ratios), 4),
        "smooth_ms": round(statistics.median(smooth_ms), 2),
        "planner_pairs": pairs,
    }


def _error(world: World, stack: NavigationStack) -> tuple[float, float]:
    tx, ty, tyaw = world.robot_pose()
    e = stack.localiser.pose
    return math.hypot(e[0] - tx, e[1] - ty), abs((e[2] - tyaw + math.pi) % (2 * math.pi) - math.pi)


def _time_to_settle(world: World, stack: NavigationStack, limit_s: float = 30.0) -> float:
    """Rotate in place until the error stays under 0.2 m / 0.2 rad for 2 s; time it."""
    start, settled_at = world.time_s, None
    while world.time_s - start < limit_s:
        world.robot.drive(0.0, 0.6)
        world.step_seconds(0.1)
        localise_tick(world.robot, stack)
        pos, yaw = _error(world, stack)
        if pos < 0.2 and yaw < 0.2:
            settled_at = world.time_s - start if settled_at is None else settled_at
            if world.time_s - start - settled_at >= 2.0:
                return settled_at
        else:
            settled_at = None
    return math.inf


def localisation_figures(seeds: int) -> dict:
    scenario = load_scenario()
    grid = cached_house_map(scenario)
    pf_ms, errors, kidnaps, globals_ = [], [], [], []
    for seed in range(seeds):
        with World(scenario.with_seed(seed)) as world:
            stack = NavigationStack(grid, np.random.default_rng(seed))
            x, y, yaw = world.robot_pose()
            stack.localiser.start_at(x, y, yaw)
            update = stack.localiser.filter.update

            def timed_update(*args, update=update):
                t0 = time.perf_counter()
                update(*args)
                pf_ms.append((time.perf_counter() - t0) * 1e3)

            stack.localiser.filter.update = timed_update  # type: ignore[method-assign]
            if seed == 0:
                for room in scenario.layout.rooms[::-1]:
                    drive_to(world.robot, world.step_seconds, stack, room.goal_xy_m,
                             on_tick=lambda w=world, s=stack: errors.append(_error(w, s)))
            stack.localiser.filter.update = update  # type: ignore[method-assign]
            here, there = KIDNAP_POSES[seed % len(KIDNAP_POSES)]
            world.set_robot_pose(*here)
            stack.localiser.start_at(*here)
            _time_to_settle(world, stack, 5.0)
            world.set_robot_pose(*there)
            assert math.hypot(here[0] - there[0], here[1] - there[1]) >= 3.0
            kidnaps.append(_time_to_settle(world, stack))
            fresh = NavigationStack(grid, np.random.default_rng(100 + seed))
            fresh.localiser.start_global()
            globals_.append(_time_to_settle(world, fresh))
    e = np.array(errors)
    return {
        "pf_update_ms": round(statistics.median(pf_ms), 3),
        "tour_rms_position_m": round(float(np.sqrt((e[:, 0] ** 2).mean())), 4),
        "tour_rms_heading_deg": round(float(np.degrees(np.sqrt((e[:, 1] ** 2).mean()))), 3),
        "kidnap_recovery_s": round(statistics.median(kidnaps), 2),
        "kidnap_recovery_max_s": round(max(kidnaps), 2),
        "global_convergence_s": round(statistics.median(globals_), 2),
        "global_convergence_max_s": round(max(globals_), 2),
        "localisation_seeds": seeds,
    }


def _view_errors(scenario: Scenario, grid: OccupancyGrid, box_ahead: bool) -> list[float]:
    """Per scene, the estimate's largest error while standing 3 s and turning once."""
    worst: list[float] = []
    for i, room in enumerate(scenario.layout.rooms):
        for heading in (0.0, math.pi):
            x, y = room.goal_xy_m
            box = ObstacleSpec((0.2, 1.0, 0.5), x + math.cos(heading) * 0.62,
                               y + math.sin(heading) * 0.62, math.degrees(heading))
            scene = dataclasses.replace(scenario.with_seed(i),
                                        obstacles=(box,) if box_ahead else ())
            with World(scene) as world:
                world.set_robot_pose(x, y, heading)
                stack = NavigationStack(grid, np.random.default_rng(i))
                stack.localiser.start_at(x, y, heading)
                error = 0.0
                for tick in range(int((3.0 + 2 * math.pi / 0.5) * 10)):
                    world.robot.drive(0.0, 0.0 if tick < 30 else 0.5)
                    world.step_seconds(0.1)
                    localise_tick(world.robot, stack)
                    error = max(error, _error(world, stack)[0])
                worst.append(error)
    return worst


def blocked_view_figures() -> dict:
    """The estimate beside a box the map lacks, right before the laser (see the docstring)."""
    scenario = load_scenario()
    grid = cached_house_map(scenario)
    blocked, clear = (_view_errors(scenario, grid, box) for box in (True, False))
    return {"blocked_view_lost": round(sum(e > 0.5 for e in blocked) / len(blocked), 3),
            "blocked_view_error_max_m": round(max(blocked), 3),
            "clear_view_error_max_m": round(max(clear), 3),
            "blocked_view_scenes": len(blocked)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=30, help="planner start/goal pairs")
    parser.add_argument("--seeds", type=int, default=3, help="kidnap/global runs")
    args = parser.parse_args()
    scenario = load_scenario()
    stack = NavigationStack(cached_house_map(scenario), np.random.default_rng(0))
    result = planner_figures(stack, args.pairs, np.random.default_rng(1))
    result.update(localisation_figures(args.seeds))
    result.update(blocked_view_figures())
    print(json.dumps(result))


if __name__ == "__main__":
    main()
