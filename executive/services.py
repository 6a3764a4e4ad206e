"""The models and maps a mission uses, loaded once per process and shared between runs.

Loading the GAN, the text encoder, EfficientNet and the house map takes a few seconds; a
second mission in the same process (an evaluation worker) reuses them. The navigation stack
holds per-run state (the particle filter), so each run gets a fresh one from the shared map.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from executive.mapping import cached_house_map
from executive.navigate import NavigationStack
from navigation.occupancy_grid import OccupancyGrid
from perception.imagination import Imaginer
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
        layout: The house the map and grammar belong to.
    """

    imaginer: Imaginer
    similarity: DeepSimilarity
    grid: OccupancyGrid
    layout: HouseLayout
    transcriber: Transcriber | None = None
    _stack: NavigationStack | None = field(default=None, repr=False)

    def navigation(self, rng: np.random.Generator) -> NavigationStack:
        """A fresh navigation stack (cost map and planner reused, new particle filter)."""
        if self._stack is None:
            self._stack = NavigationStack(self.grid, rng)
            return self._stack
        return self._stack.with_new_localiser(rng)


_LOADED: dict[str, Services] = {}


def load_services(layout: HouseLayout, audio: bool = False) -> Services:
    """The process's services for a house (loaded on first call)."""
    services = _LOADED.get(layout.name)
    if services is None:
        from sim_world.scenario import load_scenario

        grid = cached_house_map(load_scenario(layout=layout))
        services = Services(Imaginer(), DeepSimilarity(), grid, layout)
        _LOADED[layout.name] = services
    if audio and services.transcriber is None:
        services.transcriber = Transcriber(layout.room_aliases)
    return services
