import numpy as np
from scipy import ndimage

from navigation.mapping import LogOddsMapper
from tests.synthetic import ANGLES, box_room, cast_scan


def test_mapping_with_known_poses_recovers_the_room():
    truth = box_room()
    mapper = LogOddsMapper((0.0, 0.0, 6.0, 4.0), resolution_m=truth.resolution_m, margin_m=0.3)
    rng = np.random.default_rng(0)
    for x, y in ((0.6, 0.6), (3.0, 2.0), (5.4, 3.4), (2.5, 0.6), (0.8, 3.3), (5.5, 1.8)):
        for yaw in np.linspace(0, 2 * np.pi, 4, endpoint=False):
            ranges = cast_scan(truth, (x, y, yaw), ANGLES, noise_m=0.01, rng=rng,
                               lidar_offset=(0.0, 0.0))
            mapper.integrate((x, y), yaw, ranges, ANGLES, 30.0)
    built = mapper.grid()
    assert built.shape == truth.shape
    seen = ~built.unknown
    # Of the cells the survey saw, occupancy agrees with the truth almost everywhere.
    agree = (built.occupied == truth.occupied)[seen].mean()
    assert agree > 0.97
    # Obstacle faces (occupied cells next to free space) are found; free space is mostly seen.
    faces = truth.occupied & ndimage.binary_dilation(truth.free)
    assert built.occupied[faces].mean() > 0.8
    assert built.free[truth.free].mean() > 0.8
    # Nothing outside the walls is claimed free.
    assert not (built.free & truth.unknown).any()


def test_a_beam_that_hits_nothing_only_clears_space():
    mapper = LogOddsMapper((0.0, 0.0, 4.0, 4.0), 0.05, max_free_m=2.0)
    for _ in range(3):
        mapper.integrate((1.0, 1.0), 0.0, np.array([30.0]), np.array([0.0]), 30.0)
    grid = mapper.grid()
    assert not grid.occupied.any()
    r, c = grid.world_to_cell(2.0, 1.0)
    assert grid.free[r, c]
    r, c = grid.world_to_cell(3.5, 1.0)  # beyond max_free_m
    assert grid.unknown[r, c]
