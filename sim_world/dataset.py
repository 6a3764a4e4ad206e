"""The TI-GAN's training set, rendered from our own procedural fruit, with captions.

The paper trained on the Kaggle "Fruits fresh and rotten" set, which cannot be reached here,
so we render its six classes (fresh and rotten apple, banana, orange) plus the green apples
and green bananas it mentions, 300 images each by default, 64 x 64, with random instance,
viewpoint, distance, lighting and background. Greenish oranges, reddish bananas and yellow
apples are left out on purpose: imagining them from words is the test of imagination.

Format (any folder in it can be trained on)::

    DIR/images/00000.png ...
    DIR/masks/00000.png     the fruit's mask (255 on the fruit), optional in other sets
    DIR/captions.jsonl      one line per image: {"path", "mask", "captions", "class",
                            "attributes"}
    DIR/dataset.json        how it was made

Captions are generated from each image's attributes (colour, texture, shape, size,
freshness) by :func:`captions_for`; :func:`heldout_captions` phrases the same attributes
in ways training never uses, for measuring whether the GAN learned words rather than strings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from sim_world._pybullet import bullet_client, pybullet
from sim_world._quiet import quiet_c_output
from sim_world.fruit import fruit_asset, recoloured_texture_file

Progress = Callable[[int, int], None]

# Training class -> (kind, variant) of the fruit generator.
TRAINING_CLASSES: dict[str, tuple[str, str]] = {
    "fresh apple": ("apple", "red"),
    "rotten apple": ("apple", "rotten"),
    "fresh banana": ("banana", "yellow"),
    "rotten banana": ("banana", "rotten"),
    "fresh orange": ("orange", "fresh"),
    "rotten orange": ("orange", "rotten"),
    "green apple": ("apple", "green"),
    "green banana": ("banana", "green"),
}
HELD_OUT: tuple[tuple[str, str], ...] = (("orange", "greenish"), ("banana", "reddish"),
                                         ("apple", "yellow"))
HELD_OUT_HUES: dict[tuple[str, str], str] = {("orange", "greenish"): "green",
                                             ("banana", "reddish"): "red",
                                             ("apple", "yellow"): "yellow"}
"""The hue band (perception.colours.IMAGINED_BANDS) each held-out pair must be drawn in."""

# Recoloured fruit (an option of the data set, off by default): a fresh fruit of one kind with
# its peel turned to a colour the world never gives that kind, captioned with that colour, so
# that the generator sees colour words act on any kind's shape instead of each colour being
# tied to one kind. No pair comes near a held-out one (no green or yellow orange, no red or
# pink banana, no yellow apple): those stay the test of imagination.
RECOLOURS: dict[str, tuple[float, tuple[str, ...]]] = {
    # colour: (target hue in degrees, words for it)
    "red": (0.0, ("red", "bright red", "deep red", "crimson")),
    "blue": (220.0, ("blue", "bright blue", "deep blue", "pale blue")),
    "purple": (280.0, ("purple", "violet", "deep purple", "plum purple")),
    "pink": (330.0, ("pink", "bright pink", "rosy pink", "hot pink")),
    "teal": (175.0, ("teal", "turquoise", "cyan", "blue-green")),
}
RECOLOURED_CLASSES: dict[str, tuple[str, str]] = {
    # class: (kind, colour); the fresh variant of the kind is recoloured
    "blue apple": ("apple", "blue"),
    "purple apple": ("apple", "purple"),
    "pink apple": ("apple", "pink"),
    "red orange": ("orange", "red"),
    "blue orange": ("orange", "blue"),
    "purple orange": ("orange", "purple"),
    "pink orange": ("orange", "pink"),
    "blue banana": ("banana", "blue"),
    "purple banana": ("banana", "purple"),
    "teal banana": ("banana", "teal"),
}
_FRESH_VARIANT = {"apple": "red", "orange": "fresh", "banana": "yellow"}

# Tinged fruit (an option of the data set, off by default): a fresh fruit whose peel is turned
# part of the way towards another colour and captioned with that colour as a tinge or a
# blend, so that the generator sees what "greenish" and "reddish" do to a kind's own colour
# rather than only whole-peel colours. Each tinge word is shown on a kind other than its
# held-out one ("greenish" on bananas, "reddish" on oranges), and no peel comes within 60
# degrees of hue of a held-out pair of its kind. The images are labelled with their kind's
# fresh class (the discriminator's class head tells kinds and freshness; the tinge is in the
# words), so a training state of the eight classes resumes on them.
TINGED_CLASSES: dict[str, tuple[str, float]] = {
    # tinged class: (kind, peel hue in degrees; the fresh peel's is about 53 for bananas, 31
    # for oranges)
    "greenish banana": ("banana", 68.0),
    "reddish orange": ("orange", 14.0),
}
# Each kind's fresh training class (its fresh variant's), the tinged images' label.
_FRESH_CLASS = {kind: name for name, (kind, variant) in TRAINING_CLASSES.items()
                if variant == _FRESH_VARIANT[kind]}

# Words for each (kind, variant): colours, skin texture, freshness.
_COLOURS = {
    ("apple", "red"): ("red", "bright red", "deep red", "crimson"),
    ("apple", "green"): ("green", "light green", "bright green", "lime green"),
    ("apple", "yellow"): ("yellow", "golden", "golden yellow", "pale yellow"),
    ("apple", "rotten"): ("brown", "dark red and brown", "brownish red", "dull red"),
    ("orange", "fresh"): ("orange", "bright orange", "deep orange", "vivid orange"),
    ("orange", "greenish"): ("orange with a greenish tinge", "green and orange",
                             "greenish orange", "orange and green"),
    ("orange", "rotten"): ("brown", "dull orange and brown", "brownish orange", "dark orange"),
    ("banana", "yellow"): ("yellow", "bright yellow", "golden yellow", "sunny yellow"),
    ("banana", "green"): ("green", "unripe green", "light green", "bright green"),
    ("banana", "reddish"): ("red", "reddish", "dark red", "maroon"),
    ("banana", "rotten"): ("brown", "brown and black", "dark brown", "yellow and brown"),
    # tinged classes (TINGED_CLASSES)
    ("banana", "greenish"): ("yellow with a greenish tinge", "greenish yellow",
                             "yellow and green", "green and yellow"),
    ("orange", "reddish"): ("orange with a reddish tinge", "reddish orange", "red and orange",
                            "orange and red"),
}
_TEXTURES = {
    "apple": ("smooth skin", "shiny skin", "glossy skin", "a short stem"),
    "orange": ("dimpled skin", "bumpy peel", "a textured peel", "pitted skin"),
    "banana": ("smooth skin", "ridged sides", "a dark tip", "a thick stalk"),
}
_SHAPES = {"apple": ("round",), "orange": ("round", "spherical"), "banana": ("curved", "long")}
_FRESH = {"fresh": ("fresh", "ripe", "crisp", "healthy"),
          "rotten": ("rotten", "spoiled", "decaying", "mouldy")}
_ROTTEN_TEXTURES = ("dark mouldy patches", "brown spots", "dark patches", "soft bruised skin")


@dataclass(frozen=True)
class Attributes:
    """What an image shows, in words."""

    kind: str
    variant: str
    colour: str
    texture: str
    shape: str
    freshness: str
    size: str

    def as_dict(self) -> dict[str, str]:
        """For captions.jsonl."""
        return dict(self.__dict__)


def _article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def attributes_for(kind: str, variant: str, size_ratio: float, rng: np.random.Generator
                   ) -> Attributes:
    """Draw words for one image from its kind, variant and size (1.0 = nominal).

    ``variant`` is one of the fruit generator's, or a colour of :data:`RECOLOURS`.
    """
    freshness = "rotten" if variant == "rotten" else "fresh"
    textures = _ROTTEN_TEXTURES if freshness == "rotten" else _TEXTURES[kind]
    size = "small" if size_ratio < 0.95 else ("large" if size_ratio > 1.05 else "medium-sized")
    pick = lambda options: str(options[int(rng.integers(len(options)))])  # noqa: E731
    colours = _COLOURS[(kind, variant)] if (kind, variant) in _COLOURS else RECOLOURS[variant][1]
    return Attributes(kind, variant, pick(colours), pick(textures),
                      pick(_SHAPES[kind]), pick(_FRESH[freshness]), size)


def captions_for(a: Attributes) -> list[str]:
    """Training captions about colour, texture, shape and size (the dataset's phrasings).

    Long and short, adjectives first and the noun first: a mission hands the GAN what the
    person said about the object ("yellow banana", "fresh ripe orange"), so short
    descriptions are trained on as well as long templates.
    """
    colour_first = a.colour if " with " not in a.colour else a.colour.split(" with ")[0]
    tinge = a.colour[len(colour_first):] if " with " in a.colour else ""
    fresh = a.freshness
    return [
        f"{_article(fresh)} {fresh} {colour_first} {a.shape} {a.kind}{tinge}",
        f"{_article(colour_first)} {colour_first} {a.kind}{tinge} with {a.texture}",
        f"{_article(a.size)} {a.size} {fresh} {a.kind} that is {a.colour}",
        f"{_article(a.shape)} {a.shape} {colour_first} {a.kind}{tinge}",
        f"{_article(fresh)} {fresh} {a.kind}, {a.colour}, with {a.texture}",
        f"{fresh} {a.kind}",
        f"{colour_first} {a.kind}{tinge}",
        f"{_article(a.kind)} {a.kind}, {a.colour} and {a.shape}, with {a.texture}",
    ]


def heldout_captions(a: Attributes) -> list[str]:
    """Phrasings training never uses, for measuring generalisation over words."""
    return [
        f"please show me {_article(a.kind)} {a.kind} coloured {a.colour}",
        f"picture {_article(a.colour)} {a.colour} {a.kind} on the floor",
        f"the {a.kind} I want is {a.colour} and {a.freshness}",
    ]


def heldout_pair_captions(kind: str, variant: str) -> list[str]:
    """Descriptions of a held-out pair of kind and colour.

    Each of its colour phrases in the held-out phrasings (:func:`heldout_captions`) and in
    the short one a person says ("a yellow apple").
    """
    out = []
    for colour in _COLOURS[(kind, variant)]:
        a = Attributes(kind, variant, colour, _TEXTURES[kind][0], _SHAPES[kind][0], "fresh",
                       "medium-sized")
        # "an orange with a greenish tinge", not "an orange orange with ..."
        short = colour if colour.startswith(kind) else f"{colour} {kind}"
        out += [*heldout_captions(a), f"{_article(short)} {short}"]
    return out


def captions_by_class(phrase: Callable[[Attributes], list[str]] | None = None, draws: int = 3,
                      seed: int = 7) -> dict[str, list[str]]:
    """Captions of every training class: ``draws`` seeded attribute draws, each phrased.

    Args:
        phrase: How to phrase the attributes (default: :func:`heldout_captions`, the test;
            :func:`captions_for` with another ``seed`` gives a validation set in the
            training phrasings, for choosing among checkpoints without the test).
        draws: Attribute draws per class.
        seed: Seeds the draws (7 is the test's).
    """
    phrase = phrase or heldout_captions
    out: dict[str, list[str]] = {}
    for name, (kind, variant) in TRAINING_CLASSES.items():
        out[name] = [caption for draw in range(draws) for caption in phrase(
            attributes_for(kind, variant, 1.0, np.random.default_rng([seed, draw])))]
    return out


def heldout_caption_set(draws: int = 3) -> list[str]:
    """Held-out phrasings of every training class, ``draws`` attribute draws each (seeded)."""
    return [c for captions in captions_by_class(draws=draws).values() for c in captions]


FRAMINGS = ("sphere", "projected", "elongated")
ELONGATED = 2.0
"""A fruit whose longest half extent is this many times its shortest is framed by its picture
under the ``"elongated"`` framing (every banana; no apple or orange comes near)."""


@dataclass(frozen=True)
class DatasetConfig:
    """How to render the set.

    Attributes:
        per_class: Images per training class.
        views_per_instance: Images of each generated fruit instance.
        size_px: Output side.
        supersample: Render at this multiple of the size, then downsample.
        seed: The one seed.
        classes: Training classes to render (default: all of ``TRAINING_CLASSES``).
        framing: ``"sphere"``: the fruit's bounding sphere spans 45-85 % of the frame (the
            shipped TI-GAN's data; a banana, long and thin, is a small fleck in most views);
            ``"projected"``: the longer side of the fruit's picture does, from whatever side
            it is seen (:func:`frame_fruit`; bananas as large as oranges);
            ``"elongated"``: projected for long fruit (:data:`ELONGATED`: bananas), sphere
            for round fruit.
        recoloured: Images of each of :data:`RECOLOURED_CLASSES`, rendered after the
            training classes from their own random stream (0: none; the training classes'
            images are the same either way).
        tinged: Images of each of :data:`TINGED_CLASSES`, rendered last from their own
            stream (0: none).
    """

    per_class: int = 300
    views_per_instance: int = 5
    size_px: int = 64
    supersample: int = 2
    seed: int = 0
    classes: tuple[str, ...] = tuple(TRAINING_CLASSES)
    framing: str = "sphere"
    recoloured: int = 0
    tinged: int = 0

    def __post_init__(self) -> None:
        if self.framing not in FRAMINGS:
            raise ValueError(f"framing {self.framing!r}: allowed {', '.join(FRAMINGS)}")
        if self.per_class < 1 or self.views_per_instance < 1:
            raise ValueError("per_class and views_per_instance must be at least 1")
        if self.recoloured < 0 or self.tinged < 0:
            raise ValueError(f"recoloured {self.recoloured}, tinged {self.tinged}: give 0 "
                             "(none) or more images per recoloured or tinged class")
        if not 16 <= self.size_px <= 512:
            raise ValueError(f"size_px {self.size_px}: allowed 16..512")
        unknown = [c for c in self.classes if c not in TRAINING_CLASSES]
        if unknown:
            raise ValueError(f"unknown classes {unknown}; allowed: {', '.join(TRAINING_CLASSES)}")

    @property
    def images(self) -> int:
        """How many images the set holds."""
        return (self.per_class * len(self.classes) + self.recoloured * len(RECOLOURED_CLASSES)
                + self.tinged * len(TINGED_CLASSES))


def _direction(elevation: float, azimuth: float) -> np.ndarray:
    return np.array([math.cos(elevation) * math.cos(azimuth),
                     math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])


def mesh_points(path: Path, most: int = 400) -> np.ndarray:
    """Up to ``most`` vertex positions of an OBJ file, (N, 3) in its own frame."""
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    points = np.asarray(rows, dtype=np.float64)
    return points[:: max(1, len(points) // most)]


def _camera_axes(forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image right and up of a camera looking along unit ``forward``, world z up."""
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward)


def projected_box(points: np.ndarray, eye: np.ndarray, target: np.ndarray, fov_deg: float
                  ) -> tuple[np.ndarray, float, float]:
    """Where ``points`` fall in a square pinhole view of ``fov_deg``.

    Returns the centre of their bounding box and its longer side, both in units of the
    frame's side (0 is the middle, 1 the whole side), and the mean depth of the four points
    that bound it (metres along the view).
    """
    forward = (target - eye) / np.linalg.norm(target - eye)
    right, up = _camera_axes(forward)
    rel = points - eye
    depth = rel @ forward
    scale = 2 * math.tan(math.radians(fov_deg) / 2)
    xy = np.stack([rel @ right, rel @ up], axis=1) / (depth[:, None] * scale)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    bounding = np.concatenate([xy.argmin(axis=0), xy.argmax(axis=0)])
    return (lo + hi) / 2, float((hi - lo).max()), float(depth[bounding].mean())


def frame_fruit(points: np.ndarray, towards_eye: np.ndarray, fov_deg: float, fill: float,
                centre: np.ndarray | None = None, iterations: int = 10
                ) -> tuple[np.ndarray, np.ndarray]:
    """Eye and target of a camera that frames ``points`` from the direction ``towards_eye``.

    The longer side of their picture spans ``fill`` of the frame's side, and its centre
    lands on ``centre`` (frame units, as :func:`projected_box` gives them).

    A fruit is framed by what the camera sees of it, not by its bounding sphere: a banana
    seen end-on or from above is far smaller in the picture than its length says, and
    framing it by its length leaves it a thin fleck.
    """
    centre = np.zeros(2) if centre is None else np.asarray(centre, dtype=np.float64)
    towards_eye = towards_eye / np.linalg.norm(towards_eye)
    target = points.mean(axis=0)
    radius = float(np.linalg.norm(points - target, axis=1).max())
    dist = radius / math.tan(math.radians(fov_deg) / 2 * fill)
    axes = np.stack(_camera_axes(-towards_eye))
    for _ in range(iterations):
        eye = target + dist * towards_eye
        middle, side, depth = projected_box(points, eye, target, fov_deg)
        # A frame unit at the depth of the box's bounding points, in metres: move the camera
        # sideways so that the box lands on ``centre``, and along the view to scale it.
        metres = depth * 2 * math.tan(math.radians(fov_deg) / 2)
        target = target + (middle - centre) @ axes * metres
        dist -= depth * (1 - side / fill)
    return target + dist * towards_eye, target


class FruitStudio:
    """A tiny pybullet scene that photographs one fruit at a time on a random background.

    Args:
        cache_dir: Fruit asset cache (default: the user cache).
    """

    def __init__(self, cache_dir: Path | None = None) -> None:
        with quiet_c_output():
            self._p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self._cache_dir = cache_dir
        self._floor = self._quad(4.0, (0.0, 0.0, 0.0), horizontal=True)
        self._wall = self._quad(4.0, (0.0, 0.6, 0.0), horizontal=False)
        self._body: int | None = None
        self._mesh_path: Path | None = None
        self._points: np.ndarray | None = None  # read when a projected framing needs it
        self._textures: dict[Path, int] = {}

    def close(self) -> None:
        """Disconnect."""
        if self._p is not None:
            self._p.disconnect()
            self._p = None

    def __enter__(self) -> FruitStudio:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _quad(self, side: float, pos: tuple[float, float, float], horizontal: bool) -> int:
        h = side / 2
        if horizontal:
            verts = [[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]
            normal = [0, 0, 1]
        else:
            verts = [[-h, 0, 0], [h, 0, 0], [h, 0, side], [-h, 0, side]]
            normal = [0, -1, 0]
        vis = self._p.createVisualShape(pybullet.GEOM_MESH, vertices=verts,
                                        indices=[0, 1, 2, 0, 2, 3, 0, 2, 1, 0, 3, 2],
                                        normals=[normal] * 4, uvs=[[0, 0], [1, 0], [1, 1], [0, 1]])
        return int(self._p.createMultiBody(0, -1, vis, list(pos)))

    def place(self, kind: str, variant: str, instance_seed: int,
              hue_deg: float | None = None) -> float:
        """Put a new fruit instance on the floor; returns its size relative to nominal.

        ``hue_deg``: turn the peel to this hue (:func:`sim_world.fruit.recoloured_texture`);
        None: as made.
        """
        if self._body is not None:
            self._p.removeBody(self._body)
        asset = fruit_asset(kind, variant, instance_seed, self._cache_dir)
        texture_path = (asset.texture_path if hue_deg is None
                        else recoloured_texture_file(asset, hue_deg))
        vis = self._p.createVisualShape(pybullet.GEOM_MESH, fileName=str(asset.mesh_path))
        self._half = asset.half_extents_m
        self._mesh_path, self._points = asset.mesh_path, None
        self._body = int(self._p.createMultiBody(0, -1, vis, [0, 0, asset.half_extents_m[2]]))
        tex = self._textures.get(texture_path)
        if tex is None:
            tex = self._textures[texture_path] = self._p.loadTexture(str(texture_path))
        self._p.changeVisualShape(self._body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1])
        nominal = {"apple": 0.040, "orange": 0.042, "banana": 0.095}[kind]
        return max(asset.half_extents_m) / nominal

    def shoot(self, rng: np.random.Generator, size_px: int, supersample: int = 2,
              framing: str = "sphere") -> np.ndarray:
        """One photograph with random pose, framing, background and light: (H, W, 3) uint8.

        ``framing`` is how the fruit is framed (see :class:`DatasetConfig`).
        """
        return self.shoot_with_mask(rng, size_px, supersample, framing)[0]

    def _backdrop(self, rng: np.random.Generator) -> None:
        """Muted floor and wall (a grey with a mild tint), as in photographs of fruit."""
        floor = np.clip(rng.uniform(0.3, 0.9) + rng.normal(0, 0.06, 3), 0, 1)
        wall = np.clip(rng.uniform(0.4, 0.95) + rng.normal(0, 0.05, 3), 0, 1)
        self._p.changeVisualShape(self._floor, -1, rgbaColor=[*floor, 1])
        self._p.changeVisualShape(self._wall, -1, rgbaColor=[*wall, 1])
        self._p.resetBasePositionAndOrientation(self._wall, [0, rng.uniform(0.3, 1.2), 0],
                                                [0, 0, 0, 1])

    def shoot_with_mask(self, rng: np.random.Generator, size_px: int, supersample: int = 2,
                        framing: str = "sphere") -> tuple[np.ndarray, np.ndarray]:
        """:meth:`shoot`, and the fruit's mask.

        The mask is (H, W) uint8: 255 where the fruit covers a pixel, its share of the
        supersampled pixels where it covers part of one.
        """
        p = self._p
        assert self._body is not None, "place a fruit first"
        yaw = rng.uniform(-math.pi, math.pi)
        p.resetBasePositionAndOrientation(self._body, [0, 0, self._half[2]],
                                          p.getQuaternionFromEuler([0, 0, yaw]))
        self._backdrop(rng)
        fov = 40.0
        if framing == "elongated":
            framing = "projected" if max(self._half) >= ELONGATED * min(self._half) else "sphere"
        if framing == "sphere":
            # The draws in the order the shipped TI-GAN's data set was rendered with.
            radius = max(self._half)
            fill = rng.uniform(0.45, 0.85)  # share of the frame the bounding sphere spans
            dist = radius / math.tan(math.radians(fov / 2) * fill)
            elevation = math.radians(rng.uniform(10, 65))
            azimuth = rng.uniform(-0.5, 0.5) - math.pi / 2
            target = np.array([0, 0, self._half[2]]) + rng.normal(0, radius * 0.15, 3)
            eye = target + dist * _direction(elevation, azimuth)
        else:
            elevation = math.radians(rng.uniform(10, 65))
            azimuth = rng.uniform(-0.5, 0.5) - math.pi / 2
            c, s = math.cos(yaw), math.sin(yaw)
            if self._points is None:
                assert self._mesh_path is not None
                self._points = mesh_points(self._mesh_path)
            points = self._points @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
            points = points + np.array([0, 0, self._half[2]])
            fill = rng.uniform(0.45, 0.85)  # share of the frame the picture's longer side spans
            eye, target = frame_fruit(points, _direction(elevation, azimuth), fov, fill,
                                      centre=rng.normal(0, 0.05, 2).clip(-0.1, 0.1))
        view = p.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
        proj = p.computeProjectionMatrixFOV(fov, 1.0, 0.01, 10.0)
        az, el = rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(30), math.radians(85))
        side = size_px * supersample
        _, _, rgba, _, seg = p.getCameraImage(
            side, side, view, proj, renderer=pybullet.ER_TINY_RENDERER,
            lightDirection=[math.cos(az) * math.cos(el), math.sin(az) * math.cos(el),
                            math.sin(el)],
            lightColor=(1.0 - rng.uniform(0, 0.2, 3)).tolist(),
            lightAmbientCoeff=float(rng.uniform(0.4, 0.7)),
            lightDiffuseCoeff=float(rng.uniform(0.3, 0.6)),
            lightSpecularCoeff=float(rng.uniform(0.0, 0.2)), shadow=1,
        )
        img = Image.fromarray(np.asarray(rgba, dtype=np.uint8).reshape(side, side, 4)[..., :3])
        covered = np.asarray(seg).reshape(side, side) == self._body
        mask = covered.reshape(size_px, supersample, size_px, supersample).mean(axis=(1, 3))
        if supersample > 1:
            img = img.resize((size_px, size_px), Image.Resampling.LANCZOS)
        return np.asarray(img), np.round(mask * 255).astype(np.uint8)


@dataclass(frozen=True)
class _ClassPlan:
    """One class to render: what to place, how many images, and the seed of its instances."""

    name: str
    kind: str
    variant: str  # the fruit generator's
    words: str  # the caption words' variant (a RECOLOURS colour for a recoloured class)
    count: int
    seed_base: int
    hue_deg: float | None = None


def _plans(config: DatasetConfig
           ) -> tuple[list[_ClassPlan], list[_ClassPlan], list[_ClassPlan]]:
    """The training classes, the recoloured ones and the tinged ones, in rendering order."""
    base = config.seed * 1_000_000
    chosen = [(name, TRAINING_CLASSES[name]) for name in config.classes]
    training = [_ClassPlan(name, kind, variant, variant, config.per_class, base + i * 10_000)
                for i, (name, (kind, variant)) in enumerate(chosen)]
    recoloured = [_ClassPlan(name, kind, _FRESH_VARIANT[kind], colour, config.recoloured,
                             base + (100 + i) * 10_000, RECOLOURS[colour][0])
                  for i, (name, (kind, colour)) in enumerate(RECOLOURED_CLASSES.items())
                  if config.recoloured]
    # A tinged image's class is its kind's fresh class; its words carry the tinge.
    tinged = [_ClassPlan(_FRESH_CLASS[kind], kind, _FRESH_VARIANT[kind], name.split()[0],
                         config.tinged, base + (200 + i) * 10_000, hue)
              for i, (name, (kind, hue)) in enumerate(TINGED_CLASSES.items()) if config.tinged]
    return training, recoloured, tinged


def render_dataset(out_dir: Path, config: DatasetConfig | None = None,
                   progress: Progress | None = None, cache_dir: Path | None = None) -> int:
    """Render the training set into ``out_dir``; returns the number of images.

    Lines of captions.jsonl are flushed as they are written, so a crash keeps what was done.
    """
    config = config or DatasetConfig()
    for sub in ("images", "masks"):
        (out_dir / sub).mkdir(parents=True, exist_ok=True)
    training, recoloured, tinged = _plans(config)
    total = config.images
    done = 0
    with FruitStudio(cache_dir) as studio, (out_dir / "captions.jsonl").open("w") as lines:
        # Recoloured classes last, from their own stream: the training classes are the same
        # images with or without them.
        for plans, stream in ((training, 303), (recoloured, 304), (tinged, 305)):
            rng = np.random.default_rng([config.seed, stream])
            for plan in plans:
                size_ratio = 1.0
                for k in range(plan.count):
                    if k % config.views_per_instance == 0:
                        size_ratio = studio.place(plan.kind, plan.variant, plan.seed_base + k,
                                                  plan.hue_deg)
                    pixels, mask = studio.shoot_with_mask(rng, config.size_px,
                                                          config.supersample, config.framing)
                    rel, mask_rel = f"images/{done:05d}.png", f"masks/{done:05d}.png"
                    Image.fromarray(pixels).save(out_dir / rel)
                    Image.fromarray(mask).save(out_dir / mask_rel)
                    attrs = attributes_for(plan.kind, plan.words, size_ratio, rng)
                    lines.write(json.dumps({"path": rel, "mask": mask_rel,
                                            "captions": captions_for(attrs),
                                            "class": plan.name,
                                            "attributes": attrs.as_dict()}) + "\n")
                    lines.flush()
                    done += 1
                    if progress is not None:
                        progress(done, total)
    meta = {"generator": "robot-can-imagine sim_world.dataset", "images": done,
            "config": {**config.__dict__, "classes": list(config.classes)},
            "recoloured_classes": [plan.name for plan in recoloured],
            "tinged_classes": list(TINGED_CLASSES) if tinged else [],
            "held_out": [list(h) for h in HELD_OUT]}
    (out_dir / "dataset.json").write_text(json.dumps(meta, indent=2))
    return done
