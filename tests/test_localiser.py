import numpy as np

from navigation.localiser import Localiser, LocaliserConfig
from tests.synthetic import ANGLES, box_room, cast_scan


def test_measurement_updates_wait_for_motion_or_time():
    grid = box_room()
    loc = Localiser(grid, np.random.default_rng(0), LocaliserConfig(idle_update_s=1.0))
    loc.start_at(2.0, 2.0, 0.0)
    scan = cast_scan(grid, (2.0, 2.0, 0.0), ANGLES)
    assert loc.step((0.0, 0.0, 0.0), scan, ANGLES, 0.0)  # the first one always counts
    assert not loc.step((0.0, 0.0, 0.0), scan, ANGLES, 0.1)  # standing still
    assert not loc.step((0.01, 0.0, 0.0), scan, ANGLES, 0.2)  # 1 cm: not yet
    assert loc.step((0.03, 0.0, 0.0), scan, ANGLES, 0.3)  # 3 cm in all
    assert loc.step((0.03, 0.0, 0.0), scan, ANGLES, 1.4)  # a second idle
    assert abs(loc.pose[0] - 2.03) < 0.05


def test_an_odometry_jump_beyond_the_base_s_speed_is_flagged_and_not_driven():
    grid = box_room()
    loc = Localiser(grid, np.random.default_rng(0))
    loc.start_at(2.0, 2.0, 0.0)
    scan = cast_scan(grid, (2.0, 2.0, 0.0), ANGLES)
    loc.step((0.0, 0.0, 0.0), scan, ANGLES, 0.0)
    loc.step((0.1, 0.0, 0.0), cast_scan(grid, (2.1, 2.0, 0.0), ANGLES), ANGLES, 0.1)
    assert loc.jumps == 0  # 1 m/s: the base can
    # The encoders report 1.5 m in a tenth of a second; the robot stays where it was.
    for k in range(10):
        loc.step((1.6, 0.0, 0.0), cast_scan(grid, (2.1, 2.0, 0.0), ANGLES), ANGLES,
                 0.2 + 0.1 * k)
    assert loc.jumps == 1
    assert abs(loc.pose[0] - 2.1) < 0.15 and abs(loc.pose[1] - 2.0) < 0.15
