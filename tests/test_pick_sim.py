"""One pick of each kind in the simulator: the Pick subtree on the robot's own sensors."""

from __future__ import annotations

import pytest

from executive.pick_trial import pick_trial

pytestmark = pytest.mark.sim


@pytest.mark.parametrize("kind", ["apple", "orange", "banana"])
def test_the_pick_subtree_lifts_a_floor_fruit_of_each_kind(kind: str) -> None:
    result = pick_trial(kind, "floor", seed=0)
    assert result is not None
    assert result.outcome == "SUCCESS" and result.picked  # the robot says so and it is so
    assert result.sim_s < 40


def test_the_pick_subtree_lifts_a_fruit_from_a_table() -> None:
    result = pick_trial("orange", "table", seed=0)
    assert result is not None and result.support == "table"
    assert result.outcome == "SUCCESS" and result.picked


def test_a_seed_that_leaves_no_place_to_stand_by_the_table_is_no_trial() -> None:
    assert pick_trial("orange", "table", seed=1) is None
