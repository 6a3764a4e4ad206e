"""The models and maps a mission uses, loaded once per process and shared between runs.

Loading the GAN, the text encoder, EfficientNet and the house map takes a few seconds; a
second mission in the same process (an evaluation worker) reuses them. The navigation stack
holds per-run state (the particle filter), so each run gets a fresh one from the shared map.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from executive.mapping import cached_house_map, layout_key
from navigation.occupancy_grid import OccupancyGrid
from navigation.stack import NavigationStack
from perception.fruit_classifier import FruitClassifier
from perception.imagination import Imaginer, shipped_checkpoint
from perception.similarity import DeepSimilarity
from perception.speech import Transcriber
from sim_world.house import HouseLayout


@dataclass
class Services:
    """Shared, loaded-once services.

    Attributes:
        imaginer: The TI-GAN service.
        similarity: The deep-similarity model.
        grid: The house map.
        transcriber: Speech to text (loaded on first need).
        classifier: The fruit classifier of the training classes: the imaginer's critic
            (perception.imagination.Imaginer) and the closed-set baseline's scorer.
        layout: The house the map and grammar belong to.
    """

    imaginer: Imaginer
    similarity: DeepSimilarity
    grid: OccupancyGrid
    layout: HouseLayout
    transcriber: Transcriber | None = None
    classifier: FruitClassifier | None = None
    _stack: NavigationStack | None = field(default=None, repr=False)

    def navigation(self, rng: np.random.Generator) -> NavigationStack:
        """A fresh navigation stack (cost map and planner reused, new particle filter)."""
        if self._stack is None:
            self._stack = NavigationStack(self.grid, rng)
            return self._stack
        return self._stack.with_new_localiser(rng)


_LOADED: dict[str, Services] = {}


def shipped_classifier() -> Path:
    """The packaged fruit classifier (trained by the project on its own renders)."""
    return shipped_checkpoint().with_name("fruit_classifier.safetensors")


def shipped_kind_classifier() -> Path:
    """The packaged kind classifier (grey pictures; perception.fruit_classifier)."""
    return shipped_checkpoint().with_name("kind_classifier.safetensors")


def shipped_imaginer(checkpoint: Path | None = None) -> Imaginer:
    """A generator (default: the shipped one) as a mission uses it.

    The shipped classifier ranks its draws. The factorised generator draws unseen kind and
    colour pairs itself, and the same classifier keeps only draws whose shape stage drew
    the described kind; the TI-GAN cannot, and the colour words' hue is painted on its
    pictures (perception.imagination.paint_said_colour).
    """
    classifier = FruitClassifier.load(shipped_classifier())
    imaginer = Imaginer(checkpoint, critic=classifier)
    if imaginer.spec.model == "factorised":
        imaginer.kinds = classifier
    else:
        imaginer.paint = True
    return imaginer


def load_services(layout: HouseLayout, audio: bool = False) -> Services:
    """The process's services for a house, loaded on first call.

    The models are loaded once per process and shared by every house; each house gets its
    own map (cached on disk by its layout) and grammar. The speech model loads when first
    asked for.
    """
    key = f"{layout.name}-{layout_key(layout)}"
    services = _LOADED.get(key)
    if services is None:
        from sim_world.scenario import scenario_from_dict

        # The house alone: the map is of walls and furniture, whatever a run's scenario holds.
        grid = cached_house_map(scenario_from_dict({}, f"<{layout.name}>", layout))
        models = next(iter(_LOADED.values()), None)
        if models is None:
            imaginer = shipped_imaginer()
            services = Services(imaginer, DeepSimilarity(), grid, layout,
                                classifier=imaginer.critic)
        else:
            services = Services(models.imaginer, models.similarity, grid, layout,
                                classifier=models.classifier)
        _LOADED[key] = services
    if audio and services.transcriber is None:
        services.transcriber = Transcriber(layout.room_aliases)
    return services
