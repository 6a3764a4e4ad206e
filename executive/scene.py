"""`imagine scene`: pictures of a scenario's world as the robot starts in it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from PIL import Image

from sim_world.pictures import FruitMark, TopDown, draw_scan
from sim_world.scenario import Scenario, load_scenario
from sim_world.world import World


@dataclass(frozen=True)
class SceneFiles:
    """What `imagine scene` wrote."""

    top_down: Path
    camera: Path
    lidar: Path


def write_scene(scenario_path: Scenario | str | Path | None, out_dir: Path) -> SceneFiles:
    """Build the scenario's world and write the top-down view, camera frame and lidar plot.

    Args:
        scenario_path: A scenario, a scenario file, or None for the default scenario.
        out_dir: Folder for the PNGs (created if missing).

    Returns:
        The paths written.

    Raises:
        ScenarioError: If the scenario is bad.
        OSError: If the folder cannot be written.
    """
    scenario = _scenario(scenario_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    with World(scenario) as world:
        rgb, intrinsics = world.robot.render()[:2]  # the start: no fault has fired
        scan = world.robot.scan()
        x, y, yaw = world.robot_pose()
        canvas = TopDown(scenario.layout)
        canvas.fruit(
            FruitMark(o.placed.x_m, o.placed.y_m, f"[{o.placed.index}] {o.placed.variant} "
                      f"{o.placed.kind}", o.asset.mean_rgb)
            for o in world.objects
        )
        canvas.robot(x, y, yaw, hfov_deg=intrinsics.hfov_deg)
        canvas.legend([f"scenario {scenario.name} (seed {scenario.seed})",
                       "x: room goal, o: corner search points"])
    files = SceneFiles(out_dir / "top_down.png", out_dir / "camera.png", out_dir / "lidar.png")
    canvas.image.save(files.top_down)
    Image.fromarray(rgb).save(files.camera)
    draw_scan(scan).save(files.lidar)
    return files


def _scenario(given: Scenario | str | Path | None) -> Scenario:
    return given if isinstance(given, Scenario) else load_scenario(given)


def describe_scenario(scenario_path: Scenario | str | Path | None) -> list[str]:
    """What a scenario holds, as lines: its command, the rooms, the fruit and where each lies.

    Reads the file and places its fruit (no simulator).

    Raises:
        ScenarioError: If the scenario is bad.
    """
    scenario = _scenario(scenario_path)
    x, y, yaw = scenario.robot_start
    lines = [f"scenario {scenario.name} (seed {scenario.seed})",
             f"command: {scenario.command_text or scenario.command_audio or '(none)'}",
             f"robot starts at ({x:.2f}, {y:.2f}), heading {yaw:.0f} deg",
             "rooms: " + ", ".join(
                 f"{r.name} ({r.bounds.x_min_m:g}-{r.bounds.x_max_m:g} m x "
                 f"{r.bounds.y_min_m:g}-{r.bounds.y_max_m:g} m)" for r in scenario.layout.rooms)]
    for obj in scenario.placed:
        on = f"on the {obj.support_name}" if obj.support_name else "on the floor"
        lines.append(f"[{obj.index}] {obj.variant} {obj.kind} in the {obj.room} at "
                     f"({obj.x_m:.2f}, {obj.y_m:.2f}), {on}")
    target = scenario.expect_target
    lines.append("expected: " + (f"object [{target}]" if target is not None and target >= 0
                                 else "none (the commanded fruit is absent)"))
    return lines
