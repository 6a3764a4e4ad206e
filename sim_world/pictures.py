"""Pictures of a world for people: the house from above, a lidar plot.

These draw ground truth (true robot pose, which fruit is where) and are for reports and
debugging only; the executive never reads them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from PIL import Image, ImageDraw, ImageFont

from sim_world.house import HouseLayout
from sim_world.interface import LaserScan

Colour = tuple[int, int, int]


@dataclass(frozen=True)
class FruitMark:
    """A fruit to draw: where, what, and its colour."""

    x_m: float
    y_m: float
    label: str
    rgb: tuple[float, float, float]
    radius_m: float = 0.06


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


def _c(rgb: Sequence[float]) -> Colour:
    return (int(rgb[0] * 255), int(rgb[1] * 255), int(rgb[2] * 255))


class TopDown:
    """A top-down canvas of a house, metres to pixels, that overlays can be drawn on.

    Args:
        layout: The house.
        px_per_m: Scale.
        margin_px: Border around the house.
    """

    def __init__(self, layout: HouseLayout, px_per_m: float = 80.0, margin_px: int = 30) -> None:
        self.layout = layout
        self.px_per_m = px_per_m
        self.margin_px = margin_px
        ext = layout.extent
        w = int((ext.x_max_m - ext.x_min_m) * px_per_m) + 2 * margin_px
        h = int((ext.y_max_m - ext.y_min_m) * px_per_m) + 2 * margin_px
        self.image = Image.new("RGB", (w, h), (255, 255, 255))
        self.draw = ImageDraw.Draw(self.image)
        self._house()

    def px(self, x_m: float, y_m: float) -> tuple[float, float]:
        """World metres to image pixels (y up in the world, down in the image)."""
        ext = self.layout.extent
        return (
            self.margin_px + (x_m - ext.x_min_m) * self.px_per_m,
            self.margin_px + (ext.y_max_m - y_m) * self.px_per_m,
        )

    def rect(self, x0: float, y0: float, x1: float, y1: float, fill: Colour,
             outline: Colour | None = None) -> None:
        """A world-axis rectangle."""
        (a, b), (c, d) = self.px(x0, y1), self.px(x1, y0)
        self.draw.rectangle((a, b, c, d), fill=fill, outline=outline)

    def _house(self) -> None:
        for room in self.layout.rooms:
            b = room.bounds
            self.rect(b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m, _c(room.floor_rgb))
        for f in self.layout.furniture:
            for part in f.parts:
                fp = part.footprint
                self.rect(fp.x_min_m, fp.y_min_m, fp.x_max_m, fp.y_max_m, _c(part.rgb),
                          outline=(40, 40, 40))
            cx, cy = f.footprint.centre
            u, v = self.px(cx, cy)
            self.draw.text((u, v), f.name, fill=(20, 20, 20), font=_font(11), anchor="mm")
        for wall in self.layout.walls:
            fp = wall.footprint
            self.rect(fp.x_min_m, fp.y_min_m, fp.x_max_m, fp.y_max_m, (40, 40, 40))
        for room in self.layout.rooms:
            b = room.bounds
            u, v = self.px(b.x_min_m + 0.15, b.y_max_m - 0.15)
            self.draw.text((u, v), room.name.upper(), fill=(0, 0, 0), font=_font(18))
            gx, gy = self.px(*room.goal_xy_m)
            self.draw.line((gx - 6, gy - 6, gx + 6, gy + 6), fill=(200, 0, 0), width=2)
            self.draw.line((gx - 6, gy + 6, gx + 6, gy - 6), fill=(200, 0, 0), width=2)
            for cx, cy in room.corners_xy_m:
                u, v = self.px(cx, cy)
                self.draw.ellipse((u - 4, v - 4, u + 4, v + 4), outline=(200, 0, 0))

    def fruit(self, marks: Iterable[FruitMark]) -> None:
        """Draw fruit as filled discs with labels."""
        for m in marks:
            u, v = self.px(m.x_m, m.y_m)
            r = max(4.0, m.radius_m * self.px_per_m)
            self.draw.ellipse((u - r, v - r, u + r, v + r), fill=_c(m.rgb), outline=(0, 0, 0))
            self.draw.text((u + r + 2, v), m.label, fill=(0, 0, 0), font=_font(12), anchor="lm")

    def robot(self, x_m: float, y_m: float, yaw_rad: float, colour: Colour = (20, 90, 200),
              radius_m: float = 0.18, hfov_deg: float | None = 80.0) -> None:
        """Draw the robot as a disc with a heading line and, optionally, its camera wedge."""
        u, v = self.px(x_m, y_m)
        r = radius_m * self.px_per_m
        if hfov_deg is not None:
            reach = 1.5 * self.px_per_m
            half = math.radians(hfov_deg) / 2
            pts = [(u, v)] + [
                (u + reach * math.cos(yaw_rad + a), v - reach * math.sin(yaw_rad + a))
                for a in (-half, half)
            ]
            self.draw.polygon(pts, outline=colour)
        self.draw.ellipse((u - r, v - r, u + r, v + r), fill=colour, outline=(0, 0, 0))
        self.draw.line((u, v, u + r * 1.6 * math.cos(yaw_rad), v - r * 1.6 * math.sin(yaw_rad)),
                       fill=(255, 255, 255), width=3)

    def legend(self, lines: Sequence[str]) -> None:
        """A few lines of text in the bottom margin."""
        self.draw.text((self.margin_px, self.image.height - self.margin_px + 4), "   ".join(lines),
                       fill=(0, 0, 0), font=_font(13))


def draw_scan(scan: LaserScan, size_px: int = 480, view_m: float = 6.0) -> Image.Image:
    """A lidar plot in the robot frame: forward is up, range rings every metre.

    Args:
        scan: The scan.
        size_px: Image side.
        view_m: Half-width of the view in metres.

    Returns:
        The picture.
    """
    img = Image.new("RGB", (size_px, size_px), (255, 255, 255))
    d = ImageDraw.Draw(img)
    scale = size_px / (2 * view_m)
    cu, cv = size_px / 2, size_px * 0.75

    def px(x: float, y: float) -> tuple[float, float]:
        return cu - y * scale, cv - x * scale

    for ring in range(1, int(view_m) + 1):
        r = ring * scale
        d.ellipse((cu - r, cv - r, cu + r, cv + r), outline=(220, 220, 220))
        d.text((cu + 3, cv - r), f"{ring} m", fill=(150, 150, 150), font=_font(11))
    for rng_m, a in zip(scan.ranges_m.tolist(), scan.angles_rad.tolist(), strict=True):
        hit = rng_m < scan.range_max_m
        x, y = rng_m * math.cos(a), rng_m * math.sin(a)
        if hit:
            d.line((*px(0, 0), *px(x, y)), fill=(255, 225, 225))
    for rng_m, a in zip(scan.ranges_m.tolist(), scan.angles_rad.tolist(), strict=True):
        if rng_m < scan.range_max_m:
            u, v = px(rng_m * math.cos(a), rng_m * math.sin(a))
            d.ellipse((u - 2, v - 2, u + 2, v + 2), fill=(200, 0, 0))
    d.ellipse((cu - 5, cv - 5, cu + 5, cv + 5), fill=(20, 90, 200))
    d.line((cu, cv, cu, cv - 20), fill=(20, 90, 200), width=2)
    hits = int((scan.ranges_m < scan.range_max_m).sum())
    d.text((8, 8), f"lidar: {len(scan.ranges_m)} beams, {hits} hits, "
           f"{math.degrees(scan.angle_min_rad):.0f}..{math.degrees(scan.angle_max_rad):.0f} deg",
           fill=(0, 0, 0), font=_font(13))
    return img
