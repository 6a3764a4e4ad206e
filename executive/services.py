"""The models and maps a mission uses, loaded once per process and shared between runs.

Loading the GAN, the text encoder, EfficientNet and the house map takes a few seconds; a
second mission in the same process (an evaluation worker) reuses them. The navigation stack
holds per-run state (the particle filter), so each run gets a fresh one from the shared map.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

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
    _stack: dict[str, Any] = field(default_factory=dict, repr=False)

    def navigation(self, rng: np.random.Generator) -> NavigationStack:
        """A fresh navigation stack (cost map and planner reused, new particle filter)."""
        cached = self._stack.get("stack")
        if cached is None:
            cached = NavigationStack(self.grid, rng)
            self._stack["stack"] = cached
            return cached
        stack = NavigationStack.__new__(NavigationStack)
        stack.__dict__.update(cached.__dict__)
        from navigation.localiser import Localiser

        stack.rng = rng
        stack.localiser = Localiser(self.grid, rng)
        return stack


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
