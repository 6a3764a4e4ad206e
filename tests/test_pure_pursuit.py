import math

import numpy as np
import pytest

from navigation.pure_pursuit import FollowerConfig, FollowStatus, PurePursuit


def _simulate(follower, pose, dt=0.1, steps=600, scan=None):
    x, y, yaw = pose
    commands = []
    for _ in range(steps):
        v, w = follower.step((x, y, yaw), dt, *(scan or (None, None)))
        commands.append((v, w))
        if follower.status is not FollowStatus.RUNNING:
            break
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * dt
    return (x, y, yaw), np.array(commands)


def test_follows_an_l_shaped_path_to_the_goal_within_limits():
    cfg = FollowerConfig()
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    follower = PurePursuit(path, cfg)
    (x, y, _), cmds = _simulate(follower, (0.0, 0.0, 0.0))
    assert follower.status is FollowStatus.ARRIVED
    assert math.hypot(x - 2.0, y - 2.0) <= cfg.goal_tolerance_m + 1e-9
    assert np.all(np.abs(cmds[:, 0]) <= cfg.max_linear_mps + 1e-9)
    assert np.all(np.abs(cmds[:, 1]) <= cfg.max_angular_radps + 1e-9)
    dv = np.abs(np.diff(cmds[:, 0]))
    assert dv.max() <= cfg.max_linear_accel_mps2 * 0.1 + 1e-9


def test_turns_in_place_towards_a_path_behind_it():
    follower = PurePursuit(np.array([[0.0, 0.0], [-2.0, 0.1]]))
    v, w = follower.step((0.0, 0.0, 0.0), 0.1)
    assert v == 0.0 and w > 0  # the point is behind and slightly left: turn left
    follower = PurePursuit(np.array([[0.0, 0.0], [-2.0, -0.1]]))
    assert follower.step((0.0, 0.0, 0.0), 0.1)[1] < 0


def test_stops_when_the_laser_sees_something_close_ahead():
    follower = PurePursuit(np.array([[0.0, 0.0], [3.0, 0.0]]))
    angles = np.radians(np.arange(-90, 91))
    ranges = np.full(181, 5.0)
    ranges[90] = 0.15
    v, w = follower.step((0.0, 0.0, 0.0), 0.1, ranges, angles)
    assert (v, w) == (0.0, 0.0) and follower.status is FollowStatus.BLOCKED
    ranges[90] = 5.0
    ranges[0] = 0.15  # beside, not ahead: keep going
    follower.step((0.0, 0.0, 0.0), 0.1, ranges, angles)
    assert follower.status is FollowStatus.RUNNING


def test_turns_to_the_goal_heading_on_arrival():
    follower = PurePursuit(np.array([[0.0, 0.0], [1.0, 0.0]]), goal_yaw_rad=math.pi / 2)
    (_, _, yaw), _ = _simulate(follower, (0.0, 0.0, 0.0))
    assert follower.status is FollowStatus.ARRIVED
    assert abs(yaw - math.pi / 2) <= follower.config.heading_tolerance_rad + 0.05


def test_bad_paths_and_configs_are_refused():
    with pytest.raises(ValueError, match="empty path"):
        PurePursuit(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="min_lookahead_m"):
        FollowerConfig(min_lookahead_m=2.0, max_lookahead_m=1.0)
