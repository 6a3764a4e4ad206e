"""Synthetic maps, laser scans and frames for navigation and perception tests (no simulator)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from navigation.occupancy_grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

RES = 0.05


def box_room(width_m=6.0, height_m=4.0, boxes=((1.0, 1.0, 1.6, 1.5), (3.5, 2.5, 4.5, 3.2),
                                               (4.8, 0.4, 5.3, 1.2))) -> OccupancyGrid:
    """A walled room with a few solid boxes (x0, y0, x1, y1 in metres), 0.3 m unknown border."""
    margin = 0.3
    cols, rows = round((width_m + 2 * margin) / RES), round((height_m + 2 * margin) / RES)
    data = np.full((rows, cols), UNKNOWN, dtype=np.int8)
    ys, xs = (np.mgrid[0:rows, 0:cols] + 0.5) * RES - margin
    inside = (xs > 0) & (xs < width_m) & (ys > 0) & (ys < height_m)
    data[inside] = FREE
    wall = inside & ((xs < 0.1) | (xs > width_m - 0.1) | (ys < 0.1) | (ys > height_m - 0.1))
    data[wall] = OCCUPIED
    for x0, y0, x1, y1 in boxes:
        data[(xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1)] = OCCUPIED
    return OccupancyGrid(data, RES, (-margin, -margin))


def cast_scan(grid: OccupancyGrid, pose, angles, range_max=30.0, noise_m=0.0, rng=None,
              lidar_offset=(0.17, 0.0)):
    """Ranges from a lidar at the robot pose, by marching each beam through the grid."""
    x, y, yaw = pose
    sx = x + math.cos(yaw) * lidar_offset[0] - math.sin(yaw) * lidar_offset[1]
    sy = y + math.sin(yaw) * lidar_offset[0] + math.cos(yaw) * lidar_offset[1]
    step = grid.resolution_m / 4
    t = np.arange(step, range_max, step)
    ranges = np.full(len(angles), range_max)
    occ = grid.occupied
    for k, a in enumerate(angles):
        px, py = sx + t * math.cos(yaw + a), sy + t * math.sin(yaw + a)
        r = np.floor((py - grid.origin_xy_m[1]) / grid.resolution_m).astype(int)
        c = np.floor((px - grid.origin_xy_m[0]) / grid.resolution_m).astype(int)
        ok = (r >= 0) & (r < grid.shape[0]) & (c >= 0) & (c < grid.shape[1])
        hit = np.zeros(len(t), dtype=bool)
        hit[ok] = occ[r[ok], c[ok]]
        if hit.any():
            ranges[k] = t[np.argmax(hit)]
    if noise_m and rng is not None:
        ranges = np.where(ranges < range_max, ranges + rng.normal(0, noise_m, len(ranges)),
                          ranges)
    return ranges.astype(np.float32)


ANGLES = np.radians(np.arange(-90, 91, 1.0))


FRUIT_ON_WALL_FOOT = (154, 124, 13, 13)
"""The box (x, y, w, h) of the fruit in :func:`fruit_on_wall_foot`."""


def fruit_on_wall_foot(colour=(163, 116, 51)) -> np.ndarray:
    """A 320x240 frame: a small fruit on the line where a wall's foot meets the floor.

    The foot runs obliquely through the fruit, so its outline and the foot's are one edge
    contour, and the halves it cuts the fruit into are too thin to be proposed (the
    greenish orange by a wardrobe's corner in the disambiguation suite, seed 302).
    """
    frame = np.full((240, 320, 3), (200, 200, 195), np.uint8)  # the floor
    wall = np.array([[0, 0], [319, 0], [319, 90], [0, 170]])
    cv2.fillPoly(frame, [wall], (150, 152, 158))
    cv2.circle(frame, (160, 130), 6, colour, -1)
    cv2.line(frame, (0, 170), (319, 90), (150, 152, 158), 1)
    return frame
