"""Occupancy grids and the ROS map_server file format (PGM image plus YAML metadata).

Cell ``(row, col)`` covers the square whose lower-left corner is
``origin + (col, row) * resolution`` in the map frame: rows grow with y, columns with x
(the array is stored bottom row first; the PGM is written top row first, as map_server
expects). Values follow nav_msgs/OccupancyGrid: -1 unknown, 0 free .. 100 occupied.

Reference: ROS map_server documentation (YAML keys ``image``, ``resolution``, ``origin``,
``negate``, ``occupied_thresh``, ``free_thresh``; trinary interpretation).
"""

from __future__ import annotations

import math
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

UNKNOWN, FREE, OCCUPIED = -1, 0, 100
_PGM_FREE, _PGM_OCCUPIED, _PGM_UNKNOWN = 254, 0, 205


class GridGeometry:
    """Metres-to-cells arithmetic shared by every grid over the map frame.

    Subclasses provide ``resolution_m``, ``origin_xy_m`` (lower-left corner of cell (0, 0))
    and ``shape`` (rows, cols).
    """

    resolution_m: float
    origin_xy_m: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        raise NotImplementedError

    def world_to_cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, col) of the cell containing a map-frame point (may be outside the grid)."""
        ox, oy = self.origin_xy_m
        return (math.floor((y_m - oy) / self.resolution_m),
                math.floor((x_m - ox) / self.resolution_m))

    def cell_to_world(self, row: float, col: float) -> tuple[float, float]:
        """Map-frame centre of a cell."""
        ox, oy = self.origin_xy_m
        return (ox + (col + 0.5) * self.resolution_m, oy + (row + 0.5) * self.resolution_m)

    def cells_to_world(self, cells: NDArray[np.integer]) -> NDArray[np.float64]:
        """(N, 2) map-frame centres (x, y) of (N, 2) (row, col) cells."""
        c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        ox, oy = self.origin_xy_m
        return np.stack([ox + (c[:, 1] + 0.5) * self.resolution_m,
                         oy + (c[:, 0] + 0.5) * self.resolution_m], axis=1)

    def cells_inside(self, x_m: NDArray[np.floating], y_m: NDArray[np.floating]
                     ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Rows and columns of the cells containing map-frame points, those in the grid only."""
        ox, oy = self.origin_xy_m
        rows, cols = self.shape
        r = np.floor((y_m - oy) / self.resolution_m).astype(np.int64)
        c = np.floor((x_m - ox) / self.resolution_m).astype(np.int64)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        return r[inside], c[inside]

    def in_bounds(self, row: int, col: int) -> bool:
        """True if the cell is inside the grid."""
        rows, cols = self.shape
        return 0 <= row < rows and 0 <= col < cols


class MapFormatError(ValueError):
    """A map file is missing, malformed or inconsistent; the message is one line."""


@dataclass(frozen=True)
class OccupancyGrid(GridGeometry):
    """A 2D occupancy grid.

    Attributes:
        data: (rows, cols) int8, -1 unknown, 0..100 occupancy; row 0 is the lowest y.
        resolution_m: Cell side in metres.
        origin_xy_m: Map-frame position of the lower-left corner of cell (0, 0).
    """

    data: NDArray[np.int8]
    resolution_m: float
    origin_xy_m: tuple[float, float]

    def __post_init__(self) -> None:
        if self.data.ndim != 2 or self.data.dtype != np.int8:
            raise ValueError(f"grid data must be 2D int8, got {self.data.ndim}D {self.data.dtype}")
        if not (self.resolution_m > 0 and math.isfinite(self.resolution_m)):
            raise ValueError(f"resolution_m must be positive, got {self.resolution_m}")

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(self.data.shape[0]), int(self.data.shape[1]))

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """Cells at 50 or more."""
        return np.asarray(self.data >= 50)

    @property
    def free(self) -> NDArray[np.bool_]:
        """Known cells under 50."""
        return np.asarray((self.data >= 0) & (self.data < 50))

    @property
    def unknown(self) -> NDArray[np.bool_]:
        """Cells never observed."""
        return np.asarray(self.data < 0)

    def save(self, yaml_path: str | Path, occupied_thresh: float = 0.65,
             free_thresh: float = 0.196) -> Path:
        """Write ``NAME.yaml`` and ``NAME.pgm`` (binary P5) in the map_server format.

        Returns:
            The YAML path.
        """
        yaml_path = Path(yaml_path)
        pgm_path = yaml_path.with_suffix(".pgm")
        pixels = np.full(self.data.shape, _PGM_UNKNOWN, dtype=np.uint8)
        pixels[self.free] = _PGM_FREE
        pixels[self.occupied] = _PGM_OCCUPIED
        rows, cols = self.shape
        header = f"P5\n# robot-can-imagine occupancy grid\n{cols} {rows}\n255\n".encode()
        _atomic_write(pgm_path, header + np.flipud(pixels).tobytes())
        meta = {
            "image": pgm_path.name,
            "mode": "trinary",
            "resolution": float(self.resolution_m),
            "origin": [float(self.origin_xy_m[0]), float(self.origin_xy_m[1]), 0.0],
            "negate": 0,
            "occupied_thresh": occupied_thresh,
            "free_thresh": free_thresh,
        }
        _atomic_write(yaml_path, yaml.safe_dump(meta, sort_keys=False).encode())
        return yaml_path

    @staticmethod
    def load(yaml_path: str | Path) -> OccupancyGrid:
        """Read a map_server YAML and its image (PGM P5/P2, or anything Pillow reads).

        Raises:
            MapFormatError: If a file is missing or a key is wrong.
        """
        yaml_path = Path(yaml_path)
        try:
            meta = yaml.safe_load(yaml_path.read_text())
        except FileNotFoundError as e:
            raise MapFormatError(f"{yaml_path}: no such map file") from e
        except (OSError, yaml.YAMLError) as e:
            raise MapFormatError(f"{yaml_path}: not a readable YAML map: {e}") from e
        if not isinstance(meta, dict):
            raise MapFormatError(f"{yaml_path}: expected a mapping with image, resolution, origin")
        for key in ("image", "resolution", "origin"):
            if key not in meta:
                raise MapFormatError(f"{yaml_path}: {key}: is missing")
        origin = meta["origin"]
        if not (isinstance(origin, list) and len(origin) == 3):
            raise MapFormatError(f"{yaml_path}: origin: must be [x, y, yaw], got {origin!r}")
        if origin[2] != 0:
            raise MapFormatError(f"{yaml_path}: origin: a rotated map (yaw {origin[2]}) is not "
                                 "supported; use yaw 0")
        image_path = yaml_path.parent / str(meta["image"])
        pixels = _read_image(image_path)
        negate = int(meta.get("negate", 0))
        occ_t = float(meta.get("occupied_thresh", 0.65))
        free_t = float(meta.get("free_thresh", 0.196))
        p = pixels.astype(np.float64) / 255.0 if negate else (255.0 - pixels) / 255.0
        data = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
        data[p > occ_t] = OCCUPIED
        data[p < free_t] = FREE
        return OccupancyGrid(np.flipud(data).copy(), float(meta["resolution"]),
                             (float(origin[0]), float(origin[1])))


def _read_image(path: Path) -> NDArray[np.uint8]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError as e:
        raise MapFormatError(f"{path}: the map image is missing") from e
    if raw[:2] == b"P5":
        parts: list[bytes] = []
        pos = 2
        while len(parts) < 3:  # width, height, maxval; skip comments and white space
            while raw[pos : pos + 1].isspace():
                pos += 1
            if raw[pos : pos + 1] == b"#":
                pos = raw.index(b"\n", pos) + 1
                continue
            start = pos
            while not raw[pos : pos + 1].isspace():
                pos += 1
            parts.append(raw[start:pos])
        width, height, maxval = (int(x) for x in parts)
        body = raw[pos + 1 : pos + 1 + width * height]
        if maxval != 255 or len(body) != width * height:
            raise MapFormatError(f"{path}: unsupported or truncated PGM ({width}x{height}, "
                                 f"max {maxval})")
        return np.frombuffer(body, dtype=np.uint8).reshape(height, width)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("L"), dtype=np.uint8)
    except UnidentifiedImageError as e:
        raise MapFormatError(f"{path}: not an image") from e


def _atomic_write(path: Path, data: bytes) -> None:
    """Write through a temporary file of this process's own, then rename over ``path``.

    Evaluation workers may write the same cached map at once: with a shared temporary name
    one could rename the other's half-written file away.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
