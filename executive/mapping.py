"""`imagine map`: build the house's occupancy grid from the lidar at known poses.

The paper assumes a given map (built with gmapping). We build ours by mapping with known
poses: the robot is placed at a lattice of free poses covering the house, turning to four
headings at each, and every scan is folded into a log-odds grid
(:class:`navigation.mapping.LogOddsMapper`). Fruit are left out: the map is of the house.
The default house's map is cached on disk, keyed by a hash of the layout.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable
from pathlib import Path

from navigation.mapping import LogOddsMapper
from navigation.occupancy_grid import OccupancyGrid
from sim_world.fruit import default_cache_dir
from sim_world.house import HouseLayout
from sim_world.robot import LIDAR_LINK
from sim_world.scenario import Scenario, load_scenario
from sim_world.world import World

MAP_RESOLUTION_M = 0.05
_LATTICE_M = 0.4
_CLEARANCE_M = 0.3

Progress = Callable[[int, int], None]


def survey_poses(layout: HouseLayout, spacing_m: float = _LATTICE_M
                 ) -> list[tuple[float, float, float]]:
    """Poses (x, y, yaw) on a lattice over the house's free space, four headings each."""
    ext = layout.extent
    poses = []
    nx = int((ext.x_max_m - ext.x_min_m) / spacing_m)
    ny = int((ext.y_max_m - ext.y_min_m) / spacing_m)
    for i in range(nx + 1):
        for j in range(ny + 1):
            x, y = ext.x_min_m + (i + 0.5) * spacing_m, ext.y_min_m + (j + 0.5) * spacing_m
            if ext.contains(x, y) and layout.obstacle_clearance_m(x, y) >= _CLEARANCE_M:
                poses += [(x, y, k * math.pi / 2) for k in range(4)]
    return poses


def build_map(scenario: Scenario, resolution_m: float = MAP_RESOLUTION_M,
              progress: Progress | None = None) -> OccupancyGrid:
    """Survey the scenario's house (without its fruit) and return the occupancy grid."""
    empty = dataclasses.replace(scenario, objects=(), placed=())
    layout = scenario.layout
    ext = layout.extent
    mapper = LogOddsMapper((ext.x_min_m, ext.y_min_m, ext.x_max_m, ext.y_max_m), resolution_m)
    poses = survey_poses(layout)
    with World(empty) as world:
        for k, (x, y, yaw) in enumerate(poses):
            world.set_robot_pose(x, y, yaw)
            world.step(1)
            scan = world.robot.scan()
            (lx, ly, _), quat = world.link_pose(LIDAR_LINK)
            lidar_yaw = world.client.getEulerFromQuaternion(quat)[2]
            mapper.integrate((lx, ly), lidar_yaw, scan.ranges_m, scan.angles_rad,
                             scan.range_max_m)
            if progress is not None:
                progress(k + 1, len(poses))
    return mapper.grid()


def write_map_picture(grid: OccupancyGrid, path: Path, px_per_cell: int = 3) -> Path:
    """A PNG preview of a map: free white, occupied black, unknown grey."""
    import numpy as np
    from PIL import Image

    img = np.full((*grid.shape, 3), 150, dtype=np.uint8)
    img[grid.free] = 255
    img[grid.occupied] = 0
    picture = Image.fromarray(np.flipud(img))
    picture = picture.resize((grid.shape[1] * px_per_cell, grid.shape[0] * px_per_cell),
                             Image.Resampling.NEAREST)
    picture.save(path)
    return path


def layout_key(layout: HouseLayout, resolution_m: float = MAP_RESOLUTION_M) -> str:
    """A stable key of everything the map depends on."""
    text = repr((layout.name, layout.extent, layout.walls, layout.furniture,
                 layout.wall_height_m, resolution_m, _LATTICE_M, _CLEARANCE_M, 2))
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def cached_house_map(scenario: Scenario | None = None, cache_dir: Path | None = None,
                     progress: Progress | None = None) -> OccupancyGrid:
    """The house's map, built on first use and then read from the cache."""
    scenario = scenario or load_scenario()
    root = (cache_dir or default_cache_dir()) / "maps"
    path = root / f"{scenario.layout.name}-{layout_key(scenario.layout)}.yaml"
    if path.exists():
        return OccupancyGrid.load(path)
    grid = build_map(scenario, progress=progress)
    root.mkdir(parents=True, exist_ok=True)
    grid.save(path)
    return grid
