"""`imagine scene`: pictures of a scenario's world as the robot starts in it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from sim_world.pictures import FruitMark, TopDown, draw_scan
from sim_world.scenario import load_scenario
from sim_world.world import World


@dataclass(frozen=True)
class SceneFiles:
    """What `imagine scene` wrote."""

    top_down: Path
    camera: Path
    lidar: Path


def write_scene(scenario_path: str | Path | None, out_dir: Path) -> SceneFiles:
    """Build the scenario's world and write the top-down view, camera frame and lidar plot.

    Args:
        scenario_path: A scenario file, or None for the default scenario.
        out_dir: Folder for the PNGs (created if missing).

    Returns:
        The paths written.

    Raises:
        ScenarioError: If the scenario is bad.
        OSError: If the folder cannot be written.
    """
    scenario = load_scenario(scenario_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    with World(scenario) as world:
        frame = world.robot.camera()
        scan = world.robot.scan()
        x, y, yaw = world.robot_pose()
        canvas = TopDown(scenario.layout)
        canvas.fruit(
            FruitMark(o.placed.x_m, o.placed.y_m, f"[{o.placed.index}] {o.placed.variant} "
                      f"{o.placed.kind}", o.asset.mean_rgb)
            for o in world.objects
        )
        canvas.robot(x, y, yaw, hfov_deg=frame.intrinsics.hfov_deg)
        canvas.legend([f"scenario {scenario.name} (seed {scenario.seed})",
                       "x: room goal, o: corner search points"])
    files = SceneFiles(out_dir / "top_down.png", out_dir / "camera.png", out_dir / "lidar.png")
    canvas.image.save(files.top_down)
    Image.fromarray(frame.rgb).save(files.camera)
    draw_scan(scan).save(files.lidar)
    return files
