"""A mission's run folder: event log, summary, pictures.

``events.jsonl`` is written as the run goes (one JSON object per line, flushed each time:
a crash loses nothing before it); the rest at the end:

- ``summary.json``: outcome, reason, scoring against ground truth, times per phase;
- ``snapshot.txt``: the final tree snapshot;
- ``imagined.png``: the imagined pictures;
- ``map.png``: the occupancy map with the planned path, the estimated (blue) and true
  (green) trajectories, the final particles and the fruit;
- ``camera.gif``: the camera frames the search and the approach used, with the scored boxes
  (green: above the threshold).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from perception.imagination import grid as image_grid
from sim_world.scenario import Scenario

GIF_MAX_FRAMES = 240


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
        self._frames: list[Image.Image] = []
        self._seen_frames = 0
        self.estimated: list[tuple[float, float]] = []
        self.true: list[tuple[float, float]] = []

    def event(self, t_s: float, kind: str, **fields: Any) -> None:
        """Append one event (flushed at once)."""
        row = {"t": round(t_s, 3), "event": kind, **fields}
        self._events.write(json.dumps(row, default=str) + "\n")
        self._events.flush()

    def pose(self, estimated: Any, true: tuple[float, float, float]) -> None:
        """One tick's estimated and true positions."""
        if estimated is not None:
            self.estimated.append((float(estimated[0]), float(estimated[1])))
        self.true.append((true[0], true[1]))

    def frame(self, rgb: np.ndarray, candidates: list[Any] | None, threshold: float) -> None:
        """A camera frame, with the scored boxes drawn on it."""
        self._seen_frames += 1
        if (self._seen_frames - 1) % self.gif_every or len(self._frames) >= GIF_MAX_FRAMES:
            return
        image = Image.fromarray(rgb)
        draw = ImageDraw.Draw(image)
        for c in candidates or []:
            colour = (0, 220, 0) if c.score >= threshold else (255, 200, 0)
            b = c.box
            draw.rectangle((b.x, b.y, b.x + b.w - 1, b.y + b.h - 1), outline=colour, width=2)
            draw.text((b.x + 2, max(0, b.y - 11)), f"{c.score:.2f}", fill=colour)
        self._frames.append(image)

    def finish(self, summary: dict[str, Any], snapshot: str, images: list[np.ndarray],
               world: Any, stack: Any, path: np.ndarray | None) -> None:
        """Write the summary, snapshot and pictures, and close the log."""
        self.event(summary["sim_time_s"], "end", outcome=summary["outcome"],
                   reason=summary["reason"])
        self._events.close()
        (self.out_dir / "snapshot.txt").write_text(snapshot + "\n")
        if images:
            Image.fromarray(image_grid(list(images), columns=len(images))).resize(
                (96 * len(images), 96), Image.Resampling.NEAREST).save(
                self.out_dir / "imagined.png")
        self._map_picture(world, stack, path).save(self.out_dir / "map.png")
        if self._frames:
            self._frames[0].save(self.out_dir / "camera.gif", save_all=True,
                                 append_images=self._frames[1:], duration=100, loop=0)
        (self.out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    def _map_picture(self, world: Any, stack: Any, path: np.ndarray | None) -> Image.Image:
        grid = stack.grid
        scale = 3
        occ = np.asarray(grid.data if hasattr(grid, "data") else grid.occupancy)
        shade = np.where(occ > 50, 40, np.where(occ < 0, 180, 255)).astype(np.uint8)
        picture = Image.fromarray(np.flipud(shade)).convert("RGB")
        picture = picture.resize((picture.width * scale, picture.height * scale),
                                 Image.Resampling.NEAREST)
        draw = ImageDraw.Draw(picture)
        rows = occ.shape[0]

        def px(x: float, y: float) -> tuple[float, float]:
            r, c = grid.world_to_cell(x, y)
            return (c + 0.5) * scale, (rows - 1 - r + 0.5) * scale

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
        return picture
