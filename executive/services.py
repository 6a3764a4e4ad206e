"""The models and maps a mission uses, loaded once per process and shared between runs.

Loading the GAN, the text encoder, EfficientNet and the house map takes a few seconds; a
second mission in the same process (an evaluation worker) reuses them. The navigation stack
holds per-run state (the particle filter), so each run gets a fresh one from the shared map.
"""

from __future__ import annotations

import threading
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from executive.mapping import cached_house_map, layout_key
from navigation.occupancy_grid import OccupancyGrid
from navigation.stack import NavigationStack
from sim_world.house import HouseLayout

if TYPE_CHECKING:
    from perception.fruit_classifier import FruitClassifier
    from perception.imagination import Imaginer
    from perception.similarity import DeepSimilarity
    from perception.speech import Transcriber


@dataclass(frozen=True)
class Models:
    """The networks a mission uses (torch's), shared by every house.

    Attributes:
        imaginer: The generator service.
        similarity: The deep-similarity model.
        classifier: The fruit classifier of the training classes: the imaginer's critic
            (perception.imagination.Imaginer) and the closed-set baseline's scorer.
    """

    imaginer: Imaginer
    similarity: DeepSimilarity
    classifier: FruitClassifier | None


def load_models() -> Models:
    """Load the shipped generator, classifier and EfficientNet (torch is imported here)."""
    from perception.similarity import DeepSimilarity

    imaginer = shipped_imaginer()
    return Models(imaginer, DeepSimilarity(), imaginer.critic)


@dataclass
class Services:
    """Shared, loaded-once services.

    The models may still be loading (in a thread, :func:`load_services` with ``background``):
    ``models`` is a future, and ``imaginer``, ``similarity`` and ``classifier`` wait for it.

    Attributes:
        models: The networks, or their future.
        grid: The house map.
        layout: The house the map and grammar belong to.
        transcriber: Speech to text (loaded on first need).
    """

    models: Future[Models]
    grid: OccupancyGrid
    layout: HouseLayout
    transcriber: Transcriber | None = None
    _stack: NavigationStack | None = field(default=None, repr=False)

    @property
    def imaginer(self) -> Imaginer:
        """The generator (waits for the models)."""
        return self.models.result().imaginer

    @property
    def similarity(self) -> DeepSimilarity:
        """The deep-similarity model (waits for the models)."""
        return self.models.result().similarity

    @property
    def classifier(self) -> FruitClassifier | None:
        """The fruit classifier (waits for the models)."""
        return self.models.result().classifier

    def later(self, name: str) -> Future[object]:
        """A future of one of the models (``imaginer``, ``similarity``, ``classifier``)."""
        out: Future[object] = Future()

        def done(models: Future[Models]) -> None:
            try:
                out.set_result(getattr(models.result(), name))
            except BaseException as e:  # a failed load, or no such model: the waiter raises
                out.set_exception(e)

        self.models.add_done_callback(done)
        return out

    def navigation(self, rng: np.random.Generator) -> NavigationStack:
        """A fresh navigation stack (cost map and planner reused, new particle filter)."""
        if self._stack is None:
            self._stack = NavigationStack(self.grid, rng)
            return self._stack
        return self._stack.with_new_localiser(rng)


_LOADED: dict[str, Services] = {}
_MODELS: list[Future[Models]] = []


def _models(background: bool) -> Future[Models]:
    """The process's models: loading (in a daemon thread with ``background``) or loaded."""
    if _MODELS:
        return _MODELS[0]
    future: Future[Models] = Future()
    _MODELS.append(future)

    def load() -> None:
        try:
            future.set_result(load_models())
        except BaseException as e:  # the waiting mission raises it
            future.set_exception(e)

    if background:
        threading.Thread(target=load, name="load-models", daemon=True).start()
        return future
    load()
    if future.exception() is not None:
        _MODELS.clear()  # the next call tries again
        future.result()
    return future
def shipped_classifier() -> Path:
    """The packaged fruit classifier (trained by the project on its own renders)."""
    from perception.imagination import shipped_checkpoint

    return shipped_checkpoint().with_name("fruit_classifier.safetensors")


def shipped_kind_classifier() -> Path:
    """The packaged kind classifier (grey pictures; perception.fruit_classifier)."""
    from perception.imagination import shipped_checkpoint

    return shipped_checkpoint().with_name("kind_classifier.safetensors")


def shipped_imaginer(checkpoint: Path | None = None) -> Imaginer:
    """A generator (default: the shipped one) as a mission uses it.

    The shipped classifier ranks its draws. The factorised generator draws unseen kind and
    colour pairs itself, and the same classifier keeps only draws whose shape stage drew
    the described kind; the TI-GAN cannot, and the colour words' hue is painted on its
    pictures (perception.imagination.paint_said_colour).
    """
    from perception.fruit_classifier import FruitClassifier
    from perception.imagination import Imaginer

    classifier = FruitClassifier.load(shipped_classifier())
    imaginer = Imaginer(checkpoint, critic=classifier)
    if imaginer.spec.model == "factorised":
        imaginer.kinds = classifier
    else:
        imaginer.paint = True
    return imaginer


def load_services(layout: HouseLayout, audio: bool = False, background: bool = False
                  ) -> Services:
    """The process's services for a house, loaded on first call.

    The models are loaded once per process and shared by every house (with ``background``,
    in a thread, so that a mission drives off while they load); each house gets its own map
    (cached on disk by its layout) and grammar. The speech model loads when first asked for.
    """
    key = f"{layout.name}-{layout_key(layout)}"
    services = _LOADED.get(key)
    if services is None:
        from sim_world.scenario import scenario_from_dict

        models = _models(background)
        # The house alone: the map is of walls and furniture, whatever a run's scenario holds.
        grid = cached_house_map(scenario_from_dict({}, f"<{layout.name}>", layout))
        services = Services(models, grid, layout)
        _LOADED[key] = services
    if audio and services.transcriber is None:
        from perception.speech import Transcriber

        services.transcriber = Transcriber(layout.room_aliases)
    return services
