"""Magnified frames: the optical zoom of the robot interface against the digital fallback."""

import math

import cv2
import numpy as np
import pytest

from perception.magnify import MAGNIFY_ZOOM, centre_zoom, zoomed_hfov_deg


def test_digital_zoom_keeps_the_size_and_the_centre():
    rgb = np.zeros((240, 320, 3), np.uint8)
    cv2.circle(rgb, (160, 120), 10, (255, 0, 0), -1)
    out = centre_zoom(rgb, 2.0)
    assert out.shape == rgb.shape
    ys, xs = np.nonzero(out[..., 0] > 128)
    assert abs(xs.mean() - 160) < 1 and abs(ys.mean() - 120) < 1
    assert 38 <= xs.max() - xs.min() <= 44  # twice the 21-pixel diameter
    with pytest.raises(ValueError, match="must be >= 1"):
        centre_zoom(rgb, 0.5)


def test_zoom_halves_the_tangent_of_the_half_angle():
    assert zoomed_hfov_deg(80.0, 1.0) == pytest.approx(80.0)
    half = math.radians(zoomed_hfov_deg(80.0, 2.0)) / 2
    assert math.tan(half) == pytest.approx(math.tan(math.radians(40.0)) / 2)


@pytest.mark.sim
def test_the_optical_zoom_sees_what_the_centre_crop_sees_with_more_detail():
    from sim_world.scenario import load_scenario
    from sim_world.world import World

    with World(load_scenario()) as world:
        world.set_robot_pose(7.0, 2.0, 0.3)
        world.step(1)
        wide = world.robot.camera()
        tele = world.robot.camera(zoom=MAGNIFY_ZOOM)
    assert tele.intrinsics.hfov_deg == pytest.approx(zoomed_hfov_deg(wide.intrinsics.hfov_deg,
                                                                     MAGNIFY_ZOOM))
    digital = centre_zoom(wide.rgb, MAGNIFY_ZOOM)
    # The same view: the two agree far better than the wide frame agrees with the tele one.
    diff = np.abs(digital.astype(int) - tele.rgb.astype(int)).mean()
    unrelated = np.abs(wide.rgb.astype(int) - tele.rgb.astype(int)).mean()
    assert diff < 0.6 * unrelated
    # More detail: the optical zoom's image has more fine structure than the enlarged crop.
    detail = [cv2.Laplacian(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), cv2.CV_64F).var()
              for im in (tele.rgb, digital)]
    assert detail[0] > 1.3 * detail[1]
