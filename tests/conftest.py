"""Shared fixtures: a fresh asset cache per session, a clear blackboard per test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def _asset_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """Generated fruit goes to a temporary cache, so tests never depend on the user's."""
    path = tmp_path_factory.mktemp("rci-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("RCI_CACHE_DIR", str(path))
    yield path
    mp.undo()


@pytest.fixture(autouse=True)
def _clear_blackboard() -> Iterator[None]:
    """Every test starts and ends with an empty py_trees blackboard."""
    import py_trees

    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
