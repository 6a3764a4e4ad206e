"""Procedural fruit: meshes (OBJ) and textures (PNG) written by our own code, cached on disk.

Kinds and variants (the paper's six classes are fresh/rotten apple, banana, orange):

- apple: red, green, yellow, rotten. A round body, a little wider at the shoulders, with a
  stem cavity on top, a shallow calyx below and a short stem.
- orange: fresh, greenish, rotten. A slightly flattened sphere whose peel is dotted with oil
  glands (dimples, drawn as fine dark and light speckle) and a navel.
- banana: yellow, green, reddish, rotten. A curved, tapering five-sided tube lying on its
  side, with a neck and a dark tip.

Rotten variants carry brown and dark patches (and grey mould on oranges). Every instance is
jittered in size, shape and colour by its own seed, so two apples are never identical.

Meshes are in metres, centred on their bounding box, z up; a banana's curve lies in the x-y
plane so that it rests on its side. Texture atlases reserve the band of rows at the top of
the image (OBJ v near 1) for the stem colour.
"""

from __future__ import annotations

import colorsys
import hashlib
import math
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

GENERATOR_VERSION = 4
TEXTURE_PX = 256
STEM_BAND = 0.06  # top share of the texture kept for the stem / neck colour

VARIANTS: dict[str, tuple[str, ...]] = {
    "apple": ("red", "green", "yellow", "rotten"),
    "orange": ("fresh", "greenish", "rotten"),
    "banana": ("yellow", "green", "reddish", "rotten"),
}

# Base peel colours (RGB in [0, 1]) before per-instance jitter.
_BASE_RGB: dict[tuple[str, str], tuple[float, float, float]] = {
    ("apple", "red"): (0.72, 0.07, 0.08),
    ("apple", "green"): (0.52, 0.78, 0.22),
    ("apple", "yellow"): (0.93, 0.80, 0.25),
    ("apple", "rotten"): (0.55, 0.22, 0.12),
    ("orange", "fresh"): (0.98, 0.52, 0.05),
    ("orange", "greenish"): (0.90, 0.55, 0.08),
    ("orange", "rotten"): (0.72, 0.42, 0.12),
    ("banana", "yellow"): (0.96, 0.84, 0.22),
    ("banana", "green"): (0.45, 0.70, 0.18),
    ("banana", "reddish"): (0.62, 0.17, 0.16),
    ("banana", "rotten"): (0.62, 0.47, 0.16),
}


@dataclass(frozen=True)
class FruitAsset:
    """A cached fruit instance, ready to load into a simulator.

    Attributes:
        kind: apple, orange or banana.
        variant: One of ``VARIANTS[kind]``.
        instance_seed: The seed that jittered this instance.
        mesh_path: OBJ file with positions, UVs and normals, in metres.
        texture_path: PNG texture atlas.
        half_extents_m: Half the bounding box (x, y, z).
        footprint_radius_m: Radius of a circle on the floor that covers it.
        mean_rgb: Mean peel colour, in [0, 1] (for pictures).
    """

    kind: str
    variant: str
    instance_seed: int
    mesh_path: Path
    texture_path: Path
    half_extents_m: tuple[float, float, float]
    footprint_radius_m: float
    mean_rgb: tuple[float, float, float]


def default_cache_dir() -> Path:
    """Where generated assets live: ``$RCI_CACHE_DIR`` or ``~/.cache/robot-can-imagine``."""
    root = os.environ.get("RCI_CACHE_DIR")
    return Path(root) if root else Path.home() / ".cache" / "robot-can-imagine"


def check_kind_variant(kind: str, variant: str) -> None:
    """Raise ValueError naming the allowed values if the pair is unknown."""
    if kind not in VARIANTS:
        raise ValueError(f"unknown fruit kind {kind!r}; allowed: {', '.join(VARIANTS)}")
    if variant not in VARIANTS[kind]:
        raise ValueError(
            f"unknown {kind} variant {variant!r}; allowed: {', '.join(VARIANTS[kind])}"
        )


def fruit_asset(
    kind: str, variant: str, instance_seed: int, cache_dir: Path | None = None
) -> FruitAsset:
    """Generate (or reuse from the cache) one fruit instance.

    Args:
        kind: apple, orange or banana.
        variant: One of ``VARIANTS[kind]``.
        instance_seed: Seed of the instance's shape and colour jitter.
        cache_dir: Cache root; defaults to :func:`default_cache_dir`.

    Returns:
        The asset with its file paths.

    Raises:
        ValueError: If the kind or variant is unknown.
    """
    check_kind_variant(kind, variant)
    key = f"{kind}-{variant}-{instance_seed}-v{GENERATOR_VERSION}"
    digest = hashlib.sha1(key.encode()).hexdigest()[:10]
    folder = (cache_dir or default_cache_dir()) / "fruit" / f"{kind}-{variant}-{digest}"
    mesh_path, texture_path = folder / "mesh.obj", folder / "texture.png"
    rng = np.random.default_rng([instance_seed, GENERATOR_VERSION, *key.encode()])
    vertices, uvs, faces = _MESHERS[kind](rng)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    vertices = vertices - (lo + hi) / 2
    half = tuple(float(h) for h in (hi - lo) / 2)
    if mesh_path.exists() and texture_path.exists():
        texture = np.asarray(Image.open(texture_path).convert("RGB"))
    else:
        # The texture draws from its own stream so that it does not depend on the mesh.
        texture = _paint(kind, variant, np.random.default_rng([instance_seed, 17, *key.encode()]))
        folder.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(mesh_path, _obj_text(vertices, uvs, faces))
        _atomic_save_png(texture_path, texture)
    body = texture[int(TEXTURE_PX * STEM_BAND) :]
    mean = tuple(float(c) for c in body.reshape(-1, 3).mean(axis=0) / 255.0)
    return FruitAsset(
        kind=kind,
        variant=variant,
        instance_seed=instance_seed,
        mesh_path=mesh_path,
        texture_path=texture_path,
        half_extents_m=(half[0], half[1], half[2]),
        footprint_radius_m=float(math.hypot(half[0], half[1])),
        mean_rgb=(mean[0], mean[1], mean[2]),
    )


def recoloured_texture(texture: NDArray[np.uint8], hue_deg: float) -> NDArray[np.uint8]:
    """A fruit texture atlas with its peel turned to ``hue_deg``; the stem band kept.

    Every peel texel's hue moves by the same angle, from the peel's median hue to the target,
    so that streaks, spots and shading keep their variation; saturation and value are kept.
    """
    band = int(texture.shape[0] * STEM_BAND)
    hsv = np.asarray(Image.fromarray(texture[band:]).convert("HSV")).copy()
    hue = hsv[..., 0].astype(np.int64)
    # Median of a circular quantity: shift so that the peel's mode is far from the wrap.
    mode = int(np.bincount(hue.ravel(), minlength=256).argmax())
    median = (int(np.median((hue - mode + 128) % 256)) + mode - 128) % 256
    shift = round(hue_deg / 360.0 * 256) - median
    hsv[..., 0] = ((hue + shift) % 256).astype(np.uint8)
    out = texture.copy()
    out[band:] = np.asarray(Image.fromarray(hsv, mode="HSV").convert("RGB"))
    return out


def recoloured_texture_file(asset: FruitAsset, hue_deg: float) -> Path:
    """The asset's texture turned to ``hue_deg`` (:func:`recoloured_texture`), cached beside it."""
    path = asset.texture_path.with_name(f"texture-hue{round(hue_deg) % 360:03d}.png")
    if not path.exists():
        texture = np.asarray(Image.open(asset.texture_path).convert("RGB"))
        _atomic_save_png(path, recoloured_texture(texture, hue_deg))
    return path


def nominal_footprint_radius_m(kind: str) -> float:
    """An upper bound on any instance's footprint radius, for placement checks."""
    return {"apple": 0.06, "orange": 0.065, "banana": 0.12}[kind]


# --------------------------------------------------------------------------- meshes

Mesh = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]
_ROWS, _COLS = 16, 24  # latitude x longitude quads of round fruit (TinyRenderer pays per triangle)


def _grid_faces(rows: int, cols: int, offset: int = 0) -> NDArray[np.int64]:
    """Two triangles per quad of a (rows+1) x (cols+1) vertex grid, counter-clockwise."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * (cols + 1) + c
    b, d = a + 1, a + cols + 1
    e = d + 1
    tris = np.stack([np.stack([a, d, e], -1), np.stack([a, e, b], -1)], axis=2)
    return tris.reshape(-1, 3).astype(np.int64) + offset


def _tube(
    centre: NDArray[np.float64], radius: NDArray[np.float64], sides: int, v0: float, v1: float
) -> Mesh:
    """A closed-ish tube along a polyline (N, 3) with radii (N,); UV v in [v0, v1]."""
    n = len(centre)
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    ref = np.where(np.abs(tangent[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    normal = np.cross(tangent, ref)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    binormal = np.cross(tangent, normal)
    ang = np.linspace(0, 2 * np.pi, sides + 1)
    ring = np.cos(ang)[None, :, None] * normal[:, None] + np.sin(ang)[None, :, None] * binormal[
        :, None
    ]
    verts = centre[:, None] + radius[:, None, None] * ring
    u = np.linspace(0, 1, sides + 1)
    v = np.linspace(v0, v1, n)
    uv = np.stack(np.meshgrid(u, v), -1)
    return verts.reshape(-1, 3), uv.reshape(-1, 2), _grid_faces(n - 1, sides)


def _merge(*meshes: Mesh) -> Mesh:
    verts, uvs, faces, offset = [], [], [], 0
    for v, t, f in meshes:
        verts.append(v)
        uvs.append(t)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(verts), np.concatenate(uvs), np.concatenate(faces)


def _body_v(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Texture v of a body row: phi in [0, pi] maps below the stem band."""
    return (1.0 - STEM_BAND) * (1.0 - phi / np.pi)


def _apple_mesh(rng: np.random.Generator) -> Mesh:
    radius = 0.040 * rng.uniform(0.9, 1.1)
    shoulder = rng.uniform(0.04, 0.10)
    lobes = rng.uniform(0.01, 0.03)
    phase = rng.uniform(0, 2 * np.pi)
    phi = np.linspace(0, np.pi, _ROWS + 1)[:, None]
    theta = np.linspace(0, 2 * np.pi, _COLS + 1)[None, :]
    rxy = radius * np.sin(phi) * (1 + shoulder * np.cos(phi)) * (
        1 + lobes * np.cos(5 * theta + phase) * np.clip(np.cos(phi - 2.2), 0, None)
    )
    z = 0.97 * radius * np.cos(phi)
    z = z - 0.30 * radius * np.exp(-((phi / 0.42) ** 2))  # stem cavity
    z = z + 0.15 * radius * np.exp(-(((np.pi - phi) / 0.38) ** 2))  # calyx
    verts = np.stack(np.broadcast_arrays(rxy * np.cos(theta), rxy * np.sin(theta), z), -1)
    uv = np.stack(np.broadcast_arrays(theta / (2 * np.pi) + 0 * phi, _body_v(phi) + 0 * theta), -1)
    body: Mesh = (verts.reshape(-1, 3), uv.reshape(-1, 2), _grid_faces(_ROWS, _COLS))
    top = float(z[0, 0])
    lean = rng.uniform(-0.3, 0.3, size=2) * radius
    s = np.linspace(0, 1, 6)[:, None]
    stem_c = np.array([0.0, 0.0, top - 0.05 * radius]) + s * np.array(
        [lean[0], lean[1], 0.55 * radius]
    )
    stem = _tube(stem_c, np.full(6, 0.055 * radius), 8, 1.0 - STEM_BAND * 0.8, 1.0)
    return _merge(body, stem)


def _orange_mesh(rng: np.random.Generator) -> Mesh:
    radius = 0.042 * rng.uniform(0.9, 1.1)
    flat = rng.uniform(0.88, 0.96)
    phi = np.linspace(0, np.pi, _ROWS + 1)[:, None]
    theta = np.linspace(0, 2 * np.pi, _COLS + 1)[None, :]
    wobble = 1 + 0.012 * np.sin(3 * theta + rng.uniform(0, 6)) * np.sin(phi)
    rxy = radius * np.sin(phi) * wobble
    z = flat * radius * np.cos(phi) - 0.06 * radius * np.exp(-((phi / 0.3) ** 2))
    verts = np.stack(np.broadcast_arrays(rxy * np.cos(theta), rxy * np.sin(theta), z), -1)
    uv = np.stack(np.broadcast_arrays(theta / (2 * np.pi) + 0 * phi, _body_v(phi) + 0 * theta), -1)
    return verts.reshape(-1, 3), uv.reshape(-1, 2), _grid_faces(_ROWS, _COLS)


def _banana_mesh(rng: np.random.Generator) -> Mesh:
    length = 0.19 * rng.uniform(0.88, 1.12)
    bend_radius = length / rng.uniform(1.2, 1.8)
    thick = 0.018 * rng.uniform(0.9, 1.1)
    half_angle = length / (2 * bend_radius)
    s = np.linspace(0, 1, 25)  # 0 at the neck, 1 at the tip
    a = (s - 0.5) * 2 * half_angle
    centre = np.stack([bend_radius * np.sin(a), bend_radius * (1 - np.cos(a)), 0 * a], -1)
    profile = np.sin(np.pi * np.clip(s, 0, 1)) ** 0.45
    body_r = thick * np.clip(profile, 0.22, None)
    body_r[-1] = thick * 0.12
    sides = 20
    verts, uv, faces = _tube(centre, body_r, sides, 0.0, 1.0)
    # Five ridges: push the ring out at five angles.
    ang = np.linspace(0, 2 * np.pi, sides + 1)
    ridge = 1 + 0.09 * np.cos(5 * ang)
    c = np.repeat(centre, sides + 1, axis=0)
    verts = c + (verts - c) * np.tile(ridge, len(centre))[:, None]
    # Texture: u along the circumference, v along the length (body part of the atlas).
    uv = np.stack([uv[:, 0], (1.0 - STEM_BAND) * (1.0 - uv[:, 1])], -1)
    # Neck: a thin stalk continuing from the neck end, coloured from the stem band.
    t = np.linspace(0, 1, 6)[:, None]
    direction = centre[0] - centre[2]
    direction /= np.linalg.norm(direction)
    neck_c = centre[0] + t * direction * 0.03
    neck = _tube(neck_c, np.full(6, thick * 0.28), 8, 1.0 - STEM_BAND * 0.8, 1.0)
    return _merge((verts, uv, faces), neck)


_MESHERS = {"apple": _apple_mesh, "orange": _orange_mesh, "banana": _banana_mesh}


def _vertex_normals(verts: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Area-weighted normals, welded across seams so that shading has no visible seam."""
    _, weld = np.unique(np.round(verts, 6), axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    tri = verts[faces]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    acc = np.zeros((weld.max() + 1, 3))
    for k in range(3):
        np.add.at(acc, weld[faces[:, k]], face_n)
    normals = acc[weld]
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(norm > 1e-12, normals / np.maximum(norm, 1e-12), [[0.0, 0.0, 1.0]])


def _obj_text(
    verts: NDArray[np.float64], uvs: NDArray[np.float64], faces: NDArray[np.int64]
) -> str:
    normals = _vertex_normals(verts, faces)
    lines = ["# robot-can-imagine procedural fruit"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in uvs]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in normals]
    keep = np.linalg.norm(
        np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]]),
        axis=1,
    ) > 1e-14
    for a, b, c in faces[keep] + 1:
        lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
    return "\n".join(lines) + "\n"


def _private_tmp(path: Path, suffix: str = ".tmp") -> Path:
    """A temporary name beside ``path`` that no other process uses.

    Evaluation workers may generate the same fruit at once: with a shared temporary name one
    could rename the other's half-written file away.
    """
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{suffix}")


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = _private_tmp(path)
    tmp.write_text(text)
    tmp.replace(path)


def _atomic_save_png(path: Path, pixels: NDArray[np.uint8]) -> None:
    tmp = _private_tmp(path, ".png")
    Image.fromarray(pixels).save(tmp)
    tmp.replace(path)


# --------------------------------------------------------------------------- textures


def _texel_points(kind: str) -> NDArray[np.float64]:
    """A 3D point for each texel (rows from the top of the image), for seamless noise."""
    n = TEXTURE_PX
    u = (np.arange(n) + 0.5) / n
    v_img = (np.arange(n) + 0.5) / n  # 0 at the top row
    uu, vv = np.meshgrid(u, v_img)
    v = 1.0 - vv  # OBJ v
    body = np.clip(v / (1.0 - STEM_BAND), 0, 1)
    if kind == "banana":
        s = 1.0 - body  # along the length
        ang = 2 * np.pi * uu
        return np.stack([4.0 * s, np.cos(ang) * 0.5, np.sin(ang) * 0.5], -1)
    phi = np.pi * (1.0 - body)
    theta = 2 * np.pi * uu
    return np.stack([np.sin(phi) * np.cos(theta), np.sin(phi) * np.sin(theta), np.cos(phi)], -1)


def _noise(points: NDArray[np.float64], rng: np.random.Generator, freq: float, terms: int = 12
           ) -> NDArray[np.float64]:
    """Smooth random field in [-1, 1] from random Fourier features (seamless on any surface)."""
    w = rng.normal(size=(terms, 3)) * freq
    phase = rng.uniform(0, 2 * np.pi, size=terms)
    field = np.sin(points @ w.T + phase).sum(-1) / math.sqrt(terms / 2)
    return np.asarray(np.tanh(field), dtype=np.float64)


def _patches(points: NDArray[np.float64], rng: np.random.Generator, count: int, size: float,
             jag_freq: float = 6.0) -> NDArray[np.float64]:
    """Soft blotches in [0, 1] at random surface points with ragged edges."""
    flat = points.reshape(-1, 3)
    pick = rng.choice(len(flat), size=count, replace=False)
    centres = flat[pick]
    d2 = ((points[..., None, :] - centres) ** 2).sum(-1)
    radius = size * rng.uniform(0.5, 1.3, size=count)
    mask = np.exp(-d2 / radius**2).max(-1)
    jag = 0.5 + 0.5 * _noise(points, rng, jag_freq)
    return np.asarray(np.clip((mask * (0.7 + 0.6 * jag) - 0.45) * 3.0, 0, 1), dtype=np.float64)


def _jitter_rgb(rgb: tuple[float, float, float], rng: np.random.Generator) -> NDArray[np.float64]:
    h, s, v = colorsys.rgb_to_hsv(*rgb)
    h = (h + rng.normal(0, 0.012)) % 1.0
    s = float(np.clip(s * rng.uniform(0.9, 1.08), 0, 1))
    v = float(np.clip(v * rng.uniform(0.9, 1.08), 0, 1))
    return np.array(colorsys.hsv_to_rgb(h, s, v))


def _mix(base: NDArray[np.float64], colour: NDArray[np.float64] | tuple[float, ...],
         weight: NDArray[np.float64]) -> NDArray[np.float64]:
    return base * (1 - weight[..., None]) + np.asarray(colour) * weight[..., None]


def _paint(kind: str, variant: str, rng: np.random.Generator) -> NDArray[np.uint8]:
    """The texture atlas (H, W, 3) uint8 for one instance."""
    p = _texel_points(kind)
    base = _jitter_rgb(_BASE_RGB[(kind, variant)], rng)
    img = np.broadcast_to(base, (*p.shape[:2], 3)).copy()
    top = p[..., 2] if kind != "banana" else np.zeros(p.shape[:2])
    if kind == "apple":
        img = _paint_apple(img, p, top, variant, rng)
    elif kind == "orange":
        img = _paint_orange(img, p, top, variant, rng)
    else:
        img = _paint_banana(img, p, variant, rng)
    # Stem band: brown stalk (apple), green-brown stalk (banana); unused by the orange.
    band = int(TEXTURE_PX * STEM_BAND)
    stalk = (0.33, 0.22, 0.10) if kind == "apple" else (0.45, 0.42, 0.18)
    img[:band] = stalk
    return np.asarray(np.clip(img * 255.0, 0, 255).round(), dtype=np.uint8)


def _paint_apple(img: NDArray[np.float64], p: NDArray[np.float64], top: NDArray[np.float64],
                 variant: str, rng: np.random.Generator) -> NDArray[np.float64]:
    # Streaks running from the stem down, a lighter blush, a darker cavity, lenticels.
    theta = np.arctan2(p[..., 1], p[..., 0])
    streak = 0.5 + 0.5 * np.sin(theta * rng.integers(18, 30) + 3 * _noise(p, rng, 3.0))
    shade = 0.95 + 0.05 * streak + 0.06 * _noise(p, rng, 2.0)
    img = img * shade[..., None]
    if variant in ("red", "rotten"):
        blush = np.clip(0.5 + 0.5 * _noise(p, rng, 1.5), 0, 1) * 0.35
        img = _mix(img, (0.85, 0.55, 0.2) if variant == "red" else (0.6, 0.45, 0.15), blush)
    elif variant == "green":
        img = _mix(img, (0.80, 0.85, 0.35), 0.25 * np.clip(_noise(p, rng, 1.5), 0, 1))
    else:
        img = _mix(img, (0.85, 0.55, 0.20), 0.25 * np.clip(_noise(p, rng, 1.5), 0, 1))
    cavity = np.clip((top - 0.80) / 0.2, 0, 1)
    img = _mix(img, (0.45, 0.40, 0.12), 0.6 * cavity)
    dots = (rng.random(p.shape[:2]) > 0.985).astype(np.float64)
    img = _mix(img, (0.95, 0.9, 0.7), 0.5 * dots)
    if variant == "rotten":
        img = _mix(img, (0.30, 0.18, 0.08), _patches(p, rng, 5, 0.5))
        img = _mix(img, (0.12, 0.08, 0.05), _patches(p, rng, 4, 0.25))
    return img


def _paint_orange(img: NDArray[np.float64], p: NDArray[np.float64], top: NDArray[np.float64],
                  variant: str, rng: np.random.Generator) -> NDArray[np.float64]:
    # Oil glands: fine speckle of dark dimples with a light rim, plus soft mottling.
    glands = rng.random(p.shape[:2])
    dark = (glands > 0.90).astype(np.float64)
    light = ((glands > 0.72) & (glands <= 0.78)).astype(np.float64)
    img = img * (1 - 0.12 * dark[..., None]) * (1 + 0.08 * light[..., None])
    img = img * (0.94 + 0.06 * _noise(p, rng, 3.0))[..., None]
    navel = np.clip((top - 0.93) / 0.07, 0, 1)
    img = _mix(img, (0.55, 0.42, 0.10), 0.8 * navel)
    bottom = np.clip((-top - 0.95) / 0.05, 0, 1)
    img = _mix(img, (0.35, 0.40, 0.10), 0.8 * bottom)
    if variant == "greenish":
        # A green tinge that grows towards the stem end, in irregular patches.
        tinge = np.clip(0.05 + 0.5 * top + 0.45 * _noise(p, rng, 1.6), 0, 1)
        img = _mix(img, (0.45, 0.58, 0.12), 0.75 * tinge)
    elif variant == "rotten":
        img = _mix(img, (0.35, 0.22, 0.08), _patches(p, rng, 5, 0.55))
        img = _mix(img, (0.55, 0.60, 0.45), 0.9 * _patches(p, rng, 3, 0.35))
        img = _mix(img, (0.15, 0.12, 0.07), _patches(p, rng, 3, 0.22))
    return img


def _paint_banana(img: NDArray[np.float64], p: NDArray[np.float64], variant: str,
                  rng: np.random.Generator) -> NDArray[np.float64]:
    s = p[..., 0] / 4.0  # 0 at the neck, 1 at the tip
    ang = np.arctan2(p[..., 2], p[..., 1])
    ridges = np.abs(np.cos(2.5 * ang)) ** 12  # five darker edge lines
    img = img * (1 - 0.18 * ridges[..., None])
    img = img * (0.93 + 0.07 * _noise(p, rng, 2.5))[..., None]
    if variant == "yellow":
        img = _mix(img, (0.55, 0.70, 0.20), 0.35 * np.clip((0.12 - s) / 0.12, 0, 1))
        freckles = (rng.random(p.shape[:2]) > 0.993).astype(np.float64)
        img = _mix(img, (0.35, 0.22, 0.08), 0.8 * freckles)
    elif variant == "green":
        img = _mix(img, (0.70, 0.78, 0.25), 0.3 * np.clip(_noise(p, rng, 1.5), 0, 1))
    elif variant == "reddish":
        img = _mix(img, (0.45, 0.12, 0.22), 0.4 * np.clip(_noise(p, rng, 1.2), 0, 1))
    else:
        img = _mix(img, (0.30, 0.19, 0.07), _patches(p, rng, 10, 0.45))
        img = _mix(img, (0.10, 0.07, 0.04), _patches(p, rng, 8, 0.25))
    ends = np.clip((s - 0.95) / 0.03, 0, 1) + np.clip((0.04 - s) / 0.03, 0, 1)
    img = _mix(img, (0.18, 0.14, 0.08), np.clip(ends, 0, 1))
    return img
