import math

import numpy as np
import pytest
from filterpy.monte_carlo import resampling as filterpy_resampling
from hypothesis import given, settings
from hypothesis import strategies as st

from navigation.occupancy_grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from navigation.particle_filter import (
    FilterConfig,
    LikelihoodField,
    ParticleFilter,
    SensorModel,
    effective_sample_size,
    systematic_resample,
)
from tests.synthetic import ANGLES, box_room, cast_scan

weights_strategy = st.lists(st.floats(0.0, 1.0), min_size=1, max_size=300).filter(
    lambda w: sum(w) > 1e-9)


@settings(max_examples=200, deadline=None)
@given(weights_strategy, st.integers(0, 2**32 - 1))
def test_systematic_resample_counts_add_up_and_follow_the_weights(weights, seed):
    w = np.asarray(weights) / np.sum(weights)
    idx = systematic_resample(w, np.random.default_rng(seed))
    n = len(w)
    assert len(idx) == n and idx.min() >= 0 and idx.max() < n
    counts = np.bincount(idx, minlength=n)
    assert counts.sum() == n
    assert np.all(np.abs(counts - n * w) < 1.0 + 1e-9)  # the low-variance property
    assert np.all(counts[w == 0] == 0)


def test_resampler_matches_filterpy_and_survives_round_off(monkeypatch):
    rng = np.random.default_rng(7)
    w = rng.random(500)
    w /= w.sum()
    u = 0.37
    monkeypatch.setattr(filterpy_resampling, "random", lambda: u)

    class Fixed:
        def random(self):
            return u

    np.testing.assert_array_equal(systematic_resample(w, Fixed()),
                                  filterpy_resampling.systematic_resample(w))
    # Weights whose cumulative sum falls short of 1 by round-off: filterpy runs off the end.
    bad = np.full(10, 0.1) * (1 - 1e-12)
    monkeypatch.setattr(filterpy_resampling, "random", lambda: 1 - 1e-14)
    with pytest.raises(IndexError):
        filterpy_resampling.systematic_resample(bad)
    idx = systematic_resample(bad, type("R", (), {"random": lambda self: 1 - 1e-14})())
    assert idx.max() == 9


def test_a_beam_ending_just_inside_unseen_furniture_is_a_hit():
    # A table as the lidar maps it: its outline occupied, its inside never observed.
    data = np.full((40, 40), FREE, dtype=np.int8)
    data[10:30, 10:30] = OCCUPIED
    data[11:29, 11:29] = UNKNOWN
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0))
    field = LikelihoodField(grid, SensorModel())
    log_p = field.log_p.reshape(grid.shape)
    assert log_p[20, 11] == pytest.approx(log_p[20, 9])  # a cell inside, a cell short
    assert log_p[20, 11] > np.log(0.5) > np.log(0.01) > log_p[20, 20]  # deep inside: a miss


def test_a_box_the_map_lacks_before_the_laser_does_not_move_the_estimate():
    # Standing 0.55 m before a box the map does not have, which hides most beams ahead.
    world = box_room(boxes=((1.0, 1.0, 1.6, 1.5), (3.5, 2.5, 4.5, 3.2), (4.8, 0.4, 5.3, 1.2),
                            (2.75, 1.2, 2.95, 2.6)))
    grid, pose, rng = box_room(), (2.2, 1.9, 0.0), np.random.default_rng(11)
    scans = [cast_scan(world, pose, ANGLES, noise_m=0.01, rng=rng) for _ in range(5)]
    for gate_m in (0.3, 0.0):  # left out, as shipped; every beam weighed
        worst = 0.0
        for seed in range(2):
            pf = ParticleFilter(grid, np.random.default_rng(seed),
                                FilterConfig(sensor=SensorModel(short_gate_m=gate_m)))
            pf.initialise_pose(*pose, std=(0.02, 0.02, 0.02))
            for scan in scans:
                pf.update(scan, ANGLES)
                worst = max(worst, _error(pf, pose)[0])
        assert (worst < 0.1) == (gate_m > 0), (gate_m, worst)


def test_effective_sample_size():
    assert effective_sample_size(np.full(100, 0.01)) == pytest.approx(100)
    assert effective_sample_size(np.r_[1.0, np.zeros(99)]) == pytest.approx(1)


def _error(pf, pose):
    est, _ = pf.estimate()
    return math.hypot(est[0] - pose[0], est[1] - pose[1]), abs(
        (est[2] - pose[2] + math.pi) % (2 * math.pi) - math.pi)


def _turn(pf, grid, pose, steps, rng, dyaw=0.06):
    """Turn in place with noiseless odometry; feed each scan."""
    x, y, yaw = pose
    for _ in range(steps):
        pf.predict((0.0, 0.0, yaw), (0.0, 0.0, yaw + dyaw))
        yaw += dyaw
        pf.update(cast_scan(grid, (x, y, yaw), ANGLES, noise_m=0.01, rng=rng), ANGLES)
    return (x, y, yaw)


def test_converges_from_a_seeded_start_near_the_truth():
    grid = box_room()
    rng = np.random.default_rng(0)
    pf = ParticleFilter(grid, np.random.default_rng(1))
    truth = (2.5, 1.8, 0.4)
    pf.initialise_pose(truth[0] + 0.25, truth[1] - 0.2, truth[2] + 0.15, std=(0.3, 0.3, 0.2))
    assert _error(pf, truth)[0] > 0.2
    truth = _turn(pf, grid, truth, 25, rng)
    pos, yaw = _error(pf, truth)
    assert pos < 0.05 and yaw < math.radians(2)
    _, cov = pf.estimate()
    assert cov[0, 0] < 0.05**2 and cov[1, 1] < 0.05**2


def test_tracks_a_translation_through_the_motion_model():
    grid = box_room()
    rng = np.random.default_rng(2)
    pf = ParticleFilter(grid, np.random.default_rng(3))
    pose = np.array([1.0, 3.0, 0.0])
    pf.initialise_pose(*pose, std=(0.05, 0.05, 0.05))
    odom = np.zeros(3)
    for _ in range(30):  # drive 1.5 m along x, odometry 3% short
        pose[0] += 0.05
        new_odom = odom + np.array([0.05 * 0.97, 0.0, 0.0])
        pf.predict(tuple(odom), tuple(new_odom))
        odom = new_odom
        pf.update(cast_scan(grid, tuple(pose), ANGLES, noise_m=0.01, rng=rng), ANGLES)
    assert _error(pf, pose)[0] < 0.05


def test_recovers_from_a_kidnap():
    grid = box_room()
    rng = np.random.default_rng(4)
    pf = ParticleFilter(grid, np.random.default_rng(5))
    here = (1.0, 3.0, 0.0)
    pf.initialise_pose(*here, std=(0.02, 0.02, 0.02))
    _turn(pf, grid, here, 10, rng)
    there = (4.0, 1.5, 2.0)  # 3.4 m away; the filter is not told
    pose = _turn(pf, grid, there, 40, rng)
    pos, yaw = _error(pf, pose)
    assert pos < 0.2 and yaw < 0.2


def test_global_initialisation_covers_free_space_and_converges():
    grid = box_room()
    pf = ParticleFilter(grid, np.random.default_rng(6), FilterConfig(global_particles=6000))
    pf.initialise_global()
    assert len(pf.particles) == 6000
    cells = [grid.world_to_cell(x, y) for x, y, _ in pf.particles[:500]]
    assert all(grid.free[r, c] for r, c in cells)
    pose = _turn(pf, grid, (2.8, 2.0, 1.0), 60, np.random.default_rng(7))
    assert _error(pf, pose)[0] < 0.1
    assert len(pf.particles) == pf.config.particles  # the converged cloud shrank back


def test_non_finite_weights_reinitialise_instead_of_dividing():
    grid = box_room()
    pf = ParticleFilter(grid, np.random.default_rng(8))
    pf.initialise_pose(2.0, 2.0, 0.0)
    pf.particles[:] = np.nan
    pf.update(np.full(len(ANGLES), 2.0, dtype=np.float32), ANGLES)
    assert np.isfinite(pf.particles).all()
    assert len(pf.particles) == pf.config.global_particles


def test_same_seed_same_particles():
    grid = box_room()
    runs = []
    for _ in range(2):
        pf = ParticleFilter(grid, np.random.default_rng(9))
        pf.initialise_pose(2.0, 2.0, 0.0)
        _turn(pf, grid, (2.0, 2.0, 0.0), 5, np.random.default_rng(10))
        runs.append(pf.particles.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
