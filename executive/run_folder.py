"""A mission's run folder: event log, summary, pictures.

``events.jsonl`` is written as the run goes (one JSON object per line, flushed each time:
a crash loses nothing before it): status changes, blackboard writes, the ticks' visited
paths, poses, particles, plans and the camera frames kept. At the start, ``tree.json`` (the
tree's shape), ``map.json`` and ``map_base.png`` (the map, its rooms and the fruit) join it,
so that the web view (executive.view) can show the run live and replay it. At the end:

- ``summary.json``: outcome, reason, scoring against ground truth, times per phase;
- ``snapshot.txt``: the final tree snapshot;
- ``imagined.png``: the imagined pictures;
- ``map.png``: the occupancy map with the room names, the planned path, the estimated
  (blue) and true (green) trajectories, the final particles and the fruit, a legend and a
  scale bar;
- ``camera.gif``: the camera frames the search and the approach used, with the scored boxes
  (green: above the threshold) and the tracker's box (magenta, or "track lost"); then, in
  a delivery, the pick, the trip and the hand-over seen from above and behind the robot,
  its camera's frame inset.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from PIL import Image, ImageDraw

from sim_world.scenario import Scenario

GIF_MAX_FRAMES = 240
DELIVERY_MAX_FRAMES = 160  # the delivery's own share of the GIF, after the search's
MAP_SCALE = 3  # picture pixels per map cell
POSE_EVERY = 5  # ticks between logged poses
PARTICLES_EVERY = 10  # ticks between logged particle samples
PARTICLES_LOGGED = 150


def tree_shape(root: py_trees.behaviour.Behaviour) -> dict[str, Any]:
    """The tree's shape as JSON: name, kind and children of every node."""
    kinds = ((py_trees.composites.Sequence, "sequence"),
             (py_trees.composites.Selector, "selector"),
             (py_trees.composites.Parallel, "parallel"),
             (py_trees.decorators.Decorator, "decorator"))
    kind = next((k for cls, k in kinds if isinstance(root, cls)), "behaviour")
    memory = getattr(root, "memory", True)
    symbol = {"sequence": "{-}" if memory else "[-]", "selector": "{o}" if memory else "[o]",
              "parallel": "/_/", "decorator": "-^-"}.get(kind, "-->")
    return {"name": root.name, "kind": kind, "symbol": symbol,
            "children": [tree_shape(c) for c in root.children]}


class RunRecorder:
    """Collects a run's record and writes the folder.

    Args:
        out_dir: The run folder (created).
        scenario: The scenario (named in the log).
        gif_every: Keep every n-th camera frame.
    """

    def __init__(self, out_dir: Path, scenario: Scenario, gif_every: int = 2) -> None:
        self.out_dir = out_dir
        out_dir.mkdir(parents=True, exist_ok=True)
        self._events = (out_dir / "events.jsonl").open("w", encoding="utf-8")
        self.scenario = scenario
        self.gif_every = max(1, gif_every)
        self.frames: list[Image.Image] = []
        self._seen_frames = 0
        self._delivery_frames = 0
        self._poses = 0
        self.estimated: list[tuple[float, float]] = []
        self.true: list[tuple[float, float]] = []
        self.pose_error_max_m: float | None = None
        """The largest distance yet between the pose estimate and the truth (scoring only)."""

    def start(self, root: py_trees.behaviour.Behaviour, world: Any, stack: Any) -> None:
        """Write the tree's shape and the map with its rooms and fruit, for the web view."""
        (self.out_dir / "tree.json").write_text(json.dumps(tree_shape(root)) + "\n")
        grid = stack.grid
        self._map_base(grid).save(self.out_dir / "map_base.png")
        rows, cols = np.asarray(grid.data).shape
        objects = [{"label": f"[{o.placed.index}] {o.placed.variant} {o.placed.kind}",
                    "xy": [round(o.placed.x_m, 3), round(o.placed.y_m, 3)],
                    "rgb": "rgb({},{},{})".format(*(int(255 * c) for c in o.asset.mean_rgb))}
                   for o in world.objects]
        rooms = [{"name": r.name, "box": [r.bounds.x_min_m, r.bounds.y_min_m, r.bounds.x_max_m,
                                                r.bounds.y_max_m]}
                 for r in self.scenario.layout.rooms]
        meta = {"origin_xy_m": [float(v) for v in grid.origin_xy_m],
                "resolution_m": float(grid.resolution_m), "rows": int(rows), "cols": int(cols),
                "scale": MAP_SCALE, "rooms": rooms, "objects": objects}
        (self.out_dir / "map.json").write_text(json.dumps(meta) + "\n")

    def event(self, t_s: float, kind: str, **fields: Any) -> None:
        """Append one event (flushed at once)."""
        row = {"t": round(t_s, 3), "event": kind, **fields}
        self._events.write(json.dumps(row, default=str) + "\n")
        self._events.flush()

    def pose(self, t_s: float, tick: int, estimated: Any, true: tuple[float, float, float],
             particles: np.ndarray | None = None) -> None:
        """One tick's estimated and true poses (logged every few ticks, with particles)."""
        if estimated is not None:
            self.estimated.append((float(estimated[0]), float(estimated[1])))
            error = math.dist(self.estimated[-1], true[:2])
            self.pose_error_max_m = max(error, self.pose_error_max_m or 0.0)
        self.true.append((true[0], true[1]))
        self._poses += 1
        if (self._poses - 1) % POSE_EVERY == 0:
            est = None if estimated is None else [round(float(v), 3) for v in estimated[:3]]
            self.event(t_s, "pose", tick=tick, estimate=est,
                       truth=[round(float(v), 3) for v in true])
        if particles is not None and len(particles) and (self._poses - 1) % PARTICLES_EVERY == 0:
            step = max(1, len(particles) // PARTICLES_LOGGED)
            self.event(t_s, "particles", xy=np.round(particles[::step, :2], 2).tolist())

    def frame(self, t_s: float, rgb: np.ndarray, candidates: list[Any] | None,
              threshold: float, tracked: Any = None) -> None:
        """A camera frame, with the scored boxes and the tracker's box drawn on it.

        Args:
            t_s: Simulated time.
            rgb: The frame.
            candidates: Its scored boxes.
            threshold: The match threshold (boxes at or above it are green).
            tracked: While an approach runs, its followed object (behaviours.track): its
                box is drawn where the tracker says it is, or "track lost".
        """
        self._seen_frames += 1
        if (self._seen_frames - 1) % self.gif_every or len(self.frames) >= GIF_MAX_FRAMES:
            return
        image = Image.fromarray(rgb)
        draw = ImageDraw.Draw(image)
        for c in candidates or []:
            colour = (0, 220, 0) if c.score >= threshold else (255, 200, 0)
            b = c.box
            draw.rectangle((b.x, b.y, b.x + b.w - 1, b.y + b.h - 1), outline=colour, width=2)
            draw.text((b.x + 2, max(0, b.y - 11)), f"{c.score:.2f}", fill=colour)
        if tracked is not None and tracked.tracking and tracked.box is not None:
            b = tracked.box
            draw.rectangle((b.x, b.y, b.x + b.w - 1, b.y + b.h - 1), outline=(255, 0, 255),
                           width=2)
            draw.text((b.x + 2, b.y + b.h + 1), "tracked", fill=(255, 0, 255))
        elif tracked is not None:
            draw.text((4, 4), "track lost", fill=(255, 0, 255))
        self.frames.append(image)
        self.event(t_s, "frame", index=len(self.frames) - 1)

    def delivery_frame(self, t_s: float, watch_rgb: np.ndarray, camera_rgb: np.ndarray,
                       phase: str) -> None:
        """A frame of the delivery: the robot seen from outside, its camera's frame inset."""
        if self._delivery_frames >= DELIVERY_MAX_FRAMES:
            return
        self._delivery_frames += 1
        image = Image.fromarray(watch_rgb)
        inset = Image.fromarray(camera_rgb).resize((image.width // 3, image.height // 3))
        image.paste(inset, (image.width - inset.width - 2, 2))
        draw = ImageDraw.Draw(image)
        draw.rectangle((image.width - inset.width - 3, 1, image.width - 2, inset.height + 2),
                       outline=(255, 255, 255))
        draw.rectangle((2, 2, 8 + 6 * len(phase), 16), fill=(0, 0, 0))
        draw.text((5, 4), phase, fill=(255, 255, 255))
        self.frames.append(image)
        self.event(t_s, "frame", index=len(self.frames) - 1)

    def finish(self, summary: dict[str, Any], snapshot: str, images: list[np.ndarray],
               world: Any, stack: Any, path: np.ndarray | None) -> None:
        """Write the summary, snapshot and pictures, and close the log."""
        self.event(summary["sim_time_s"], "end", outcome=summary["outcome"],
                   reason=summary["reason"])
        self._events.close()
        (self.out_dir / "snapshot.txt").write_text(snapshot + "\n")
        if images:
            from perception.imagination import grid as image_grid  # torch: not before a run

            Image.fromarray(image_grid(list(images), columns=len(images))).resize(
                (96 * len(images), 96), Image.Resampling.NEAREST).save(
                self.out_dir / "imagined.png")
        self._map_picture(world, stack, path, "picked" in summary).save(self.out_dir / "map.png")
        if self.frames:
            # Octree palettes: far quicker than PIL's default median cut, and alike to the eye.
            frames = [f.quantize(256, method=Image.Quantize.FASTOCTREE) for f in self.frames]
            frames[0].save(self.out_dir / "camera.gif", save_all=True, append_images=frames[1:],
                           duration=100, loop=0)
        (self.out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    def _map_base(self, grid: Any, marked: np.ndarray | None = None) -> Image.Image:
        """The occupancy map, ``MAP_SCALE`` pixels a cell, north up; marked cells magenta."""
        occ = np.asarray(grid.data)
        shade = np.where(occ > 50, 40, np.where(occ < 0, 180, 255)).astype(np.uint8)
        rgb = np.repeat(shade[..., None], 3, axis=2)
        if marked is not None:
            rgb[marked] = MARKED_RGB
        picture = Image.fromarray(np.flipud(rgb))
        return picture.resize((picture.width * MAP_SCALE, picture.height * MAP_SCALE),
                              Image.Resampling.NEAREST)

    def _map_picture(self, world: Any, stack: Any, path: np.ndarray | None,
                     delivery: bool = False) -> Image.Image:
        grid = stack.grid
        layer = getattr(stack, "layer", None)
        picture = self._map_base(grid, None if layer is None else layer.marked)
        draw = ImageDraw.Draw(picture)
        rows = np.asarray(grid.data).shape[0]

        def px(x: float, y: float) -> tuple[float, float]:
            r, c = grid.world_to_cell(x, y)
            return (c + 0.5) * MAP_SCALE, (rows - 1 - r + 0.5) * MAP_SCALE

        for room in self.scenario.layout.rooms:
            b = room.bounds
            u, v = px(0.5 * (b.x_min_m + b.x_max_m), b.y_max_m - 0.35)
            draw.text((u - 3 * len(room.name), v), room.name, fill=(69, 90, 100))
        particles = getattr(stack.localiser.filter, "particles", np.zeros((0, 3)))
        for x, y in particles[:: max(1, len(particles) // 500), :2]:
            u, v = px(float(x), float(y))
            draw.point((u, v), fill=(255, 0, 0))
        if path is not None and len(path) > 1:
            draw.line([px(float(x), float(y)) for x, y in path], fill=(255, 140, 0), width=2)
        for trail, colour in ((self.true, (0, 170, 0)), (self.estimated, (30, 80, 220))):
            if len(trail) > 1:
                draw.line([px(x, y) for x, y in trail], fill=colour, width=2)
        for obj in world.objects:
            u, v = px(obj.placed.x_m, obj.placed.y_m)
            draw.ellipse((u - 5, v - 5, u + 5, v + 5), outline=(0, 0, 0),
                         fill=tuple(int(255 * c) for c in obj.asset.mean_rgb))
            draw.text((u + 7, v - 6), f"[{obj.placed.index}] {obj.placed.variant} "
                      f"{obj.placed.kind}", fill=(0, 0, 0))
        if delivery:
            _delivery_marks(draw, px, world, self.scenario)
        _legend_and_scale(draw, picture.height, grid.resolution_m)
        return picture


def _delivery_marks(draw: ImageDraw.ImageDraw, px: Any, world: Any, scenario: Scenario) -> None:
    """The person, and where each fruit the arm moved ended (a ring, a line from its start)."""
    u, v = px(*scenario.person_xy)
    draw.polygon([(u, v - 7), (u + 7, v), (u, v + 7), (u - 7, v)], fill=PERSON_RGB,
                 outline=(0, 0, 0))
    draw.text((u + 9, v - 16), "person", fill=PERSON_RGB)
    for obj in world.objects:
        x, y, _ = world.object_xyz(obj.placed.index)
        if np.hypot(x - obj.placed.x_m, y - obj.placed.y_m) < 0.05:
            continue
        start, end = px(obj.placed.x_m, obj.placed.y_m), px(x, y)
        draw.line([start, end], fill=(0, 0, 0), width=1)
        draw.ellipse((end[0] - 5, end[1] - 5, end[0] + 5, end[1] + 5), outline=(0, 0, 0),
                     width=2)
        draw.text((end[0] + 7, end[1] + 2), f"[{obj.placed.index}] at the end", fill=(0, 0, 0))


PERSON_RGB = (120, 40, 200)
MARKED_RGB = (200, 0, 200)
LEGEND = (("planned path", (255, 140, 0)), ("true trajectory", (0, 170, 0)),
          ("estimated trajectory", (30, 80, 220)), ("particles (end)", (255, 0, 0)),
          ("marked by the laser", MARKED_RGB))
"""Each line's label and colour (the marked cells: obstacles the map lacks, at the end)."""


def _legend_and_scale(draw: ImageDraw.ImageDraw, height_px: int, resolution_m: float) -> None:
    """A legend of the lines' colours and a 1 m scale bar, bottom left."""
    x, y = 8, height_px - 14 * (len(LEGEND) + 2)
    draw.rectangle((x - 4, y - 4, x + 150, height_px - 4), fill=(255, 255, 255),
                   outline=(120, 120, 120))
    for k, (label, colour) in enumerate(LEGEND):
        draw.line((x, y + 14 * k + 6, x + 18, y + 14 * k + 6), fill=colour, width=3)
        draw.text((x + 24, y + 14 * k), label, fill=(0, 0, 0))
    metre_px = MAP_SCALE / resolution_m
    bar_y = y + 14 * len(LEGEND) + 8
    draw.line((x, bar_y, x + metre_px, bar_y), fill=(0, 0, 0), width=3)
    draw.text((x + metre_px + 6, bar_y - 6), "1 m", fill=(0, 0, 0))
