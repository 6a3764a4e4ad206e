"""Generated houses: valid, connected, furnished, the same for a seed, and drawn by the CLI."""

import numpy as np
import pytest

from sim_world.house_file import (
    REQUIRED_ROOMS,
    ROOM_MIN_M,
    clearance_grid,
    load_house,
    reachable_cells,
    write_house,
)
from sim_world.house_gen import generate_house, generated_house_dict

SEEDS = range(6)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_generated_house_is_valid_connected_and_furnished(seed, tmp_path):
    house = generate_house(seed)
    names = [r.name for r in house.rooms]
    assert 4 <= len(names) <= 6 and set(REQUIRED_ROOMS) <= set(names)
    assert all(min(r.bounds.size) >= ROOM_MIN_M for r in house.rooms)
    for room in REQUIRED_ROOMS:
        assert any(f.room == room and f.is_support for f in house.furniture), room
    # Every stored point is reachable from the start over free space (0.25 m clear).
    clear = clearance_grid(house.extent, house.walls, house.furniture)
    sx, sy, _ = house.default_start
    reach = reachable_cells(clear.distance >= 0.25, (int(sy / 0.05), int(sx / 0.05)))
    for room in house.rooms:
        for x, y in (room.goal_xy_m, *room.corners_xy_m):
            assert reach[int(y / 0.05), int(x / 0.05)], (room.name, x, y)
            assert house.room_at(x, y) is room
    assert load_house(write_house(house, tmp_path / "h.toml")) == house


def test_the_same_seed_gives_the_same_house_and_others_differ():
    assert generated_house_dict(3) == generated_house_dict(3)
    sizes = {tuple(generate_house(s).extent.size) for s in SEEDS}
    assert len(sizes) >= 5
    with pytest.raises(ValueError, match="seed -1"):
        generated_house_dict(-1)


def test_reachable_cells_floods_through_gaps_only():
    free = np.ones((5, 7), dtype=bool)
    free[:, 3] = False
    assert reachable_cells(free, (0, 0)).sum() == 15
    free[4, 3] = True
    assert reachable_cells(free, (0, 0)).sum() == 31
    assert not reachable_cells(free, (0, 3)).any()
