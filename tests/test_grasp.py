"""The arm's pure parts: its moves (navigation/grasp.py), where the fruit is (perception/locate.py).

The depth images are ray-cast here: a ball of a fruit's size on the floor or a table, seen by
the robot's camera, so the estimate is checked against a known centre and top.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.grasp import GraspConfig, hand_over_point, hover_point, lowest_m, straight
from perception.locate import depth_points, locate_by_laser, locate_in_depth, surface_in_depth
from perception.proposals import Box
from perception.support import CameraMount
from sim_world.interface import CameraIntrinsics

MOUNT = CameraMount()
K = CameraIntrinsics(320, 240, 80.0)


def _rays() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each pixel's ray in the base frame, scaled to one metre along the optical axis."""
    vs, us = np.mgrid[0:K.height_px, 0:K.width_px]
    a = (us + 0.5 - K.cx_px) / K.fx_px
    b = (vs + 0.5 - K.cy_px) / K.fy_px
    p = MOUNT.pitch_rad
    d = np.stack([math.cos(p) - b * math.sin(p), -a, -math.sin(p) - b * math.cos(p)], axis=-1)
    return np.array([MOUNT.forward_m, 0.0, MOUNT.height_m]), d, np.stack([us, vs], -1)


def _depth(ball: tuple[float, float, float, float], surface_m: float = 0.0) -> np.ndarray:
    """Depth image of a ball (x, y, z of its centre, radius) over a plane at ``surface_m``."""
    o, d, _ = _rays()
    t_plane = (surface_m - o[2]) / d[..., 2]
    t = np.where(t_plane > 0, t_plane, np.inf)
    centre, r = np.array(ball[:3]), ball[3]
    oc = o - centre
    bq = np.einsum("ijk,k->ij", d, oc)
    aq = np.einsum("ijk,ijk->ij", d, d)
    disc = bq ** 2 - aq * (oc @ oc - r * r)
    hit = disc >= 0
    t_ball = np.where(hit, (-bq - np.sqrt(np.where(hit, disc, 0))) / aq, np.inf)
    return np.minimum(t, t_ball).astype(np.float32)


def _box_of(ball: tuple[float, float, float, float], surface_m: float = 0.0,
            margin_px: int = 4) -> Box:
    """The pixels the ball covers, as a box with a margin."""
    plain = _depth((0, 0, -9, 0.001), surface_m)
    with_ball = _depth(ball, surface_m)
    vs, us = np.nonzero(np.abs(with_ball - plain) > 1e-4)
    return Box(int(us.min()) - margin_px, int(vs.min()) - margin_px,
               int(us.max() - us.min()) + 2 * margin_px, int(vs.max() - vs.min()) + 2 * margin_px)


def test_straight_steps_are_short_and_end_at_the_goal() -> None:
    points = straight((0.0, 0.0, 0.5), (0.3, 0.1, 0.2), 0.02)
    assert points[-1] == pytest.approx((0.3, 0.1, 0.2))
    hops = [math.dist(a, b) for a, b in zip([(0.0, 0.0, 0.5), *points], points, strict=False)]
    assert max(hops) <= 0.02 + 1e-9
    assert straight((0, 0, 0), (0, 0, 0), 0.02) == [(0.0, 0.0, 0.0)]
    with pytest.raises(ValueError):
        straight((0, 0, 0), (1, 0, 0), 0.0)


def test_hover_and_lowest_respect_the_top_and_the_surface() -> None:
    c = GraspConfig()
    assert hover_point(0.4, 0.0, 0.08, 0.0, c)[2] == pytest.approx(0.08 + c.hover_m)
    # Not knowing the top (the laser), it hovers over the tallest fruit on that surface.
    assert hover_point(0.4, 0.0, None, 0.75, c)[2] == pytest.approx(0.75 + c.tallest_m
                                                                    + c.hover_m)
    assert lowest_m(0.08, 0.0, c) == pytest.approx(0.08 - c.below_top_m)
    assert lowest_m(None, 0.75, c) == pytest.approx(0.75 + c.floor_clear_m)
    # A top seen too low never sends the cup into the surface.
    assert lowest_m(0.76, 0.75, c) == pytest.approx(0.75 + c.floor_clear_m)


def test_hand_over_goes_towards_the_person_within_the_arms_range() -> None:
    c = GraspConfig()
    far = hand_over_point((3.0, 3.0), 0.07, c)
    assert math.hypot(far[0], far[1]) == pytest.approx(c.hand_over_m[1])
    assert math.atan2(far[1], far[0]) == pytest.approx(math.pi / 4)
    assert far[2] == pytest.approx(0.07 + c.drop_m)
    near = hand_over_point((0.05, 0.0), 0.07, c)
    assert math.hypot(near[0], near[1]) == pytest.approx(c.hand_over_m[0])


def test_depth_points_put_the_floor_at_zero() -> None:
    depth = _depth((0, 0, -9, 0.001))
    pts = depth_points(depth, Box(100, 150, 40, 40), K, MOUNT)
    assert len(pts) == 1600
    assert np.abs(pts[:, 2]).max() < 1e-6


@pytest.mark.parametrize("x, y, r, surface", [(0.7, 0.0, 0.04, 0.0), (0.75, 0.08, 0.035, 0.0),
                                               (0.5, -0.1, 0.04, 0.45), (0.68, 0.03, 0.02, 0.0)])
def test_locate_in_depth_finds_the_balls_centre_and_top(x: float, y: float, r: float,
                                                        surface: float) -> None:
    ball = (x, y, surface + r, r)
    depth = _depth(ball, surface)
    grasp = locate_in_depth(depth, _box_of(ball, surface), K, MOUNT, surface)
    assert grasp is not None
    assert math.dist((grasp.x_m, grasp.y_m), (x, y)) < 0.012
    assert grasp.top_m == pytest.approx(surface + 2 * r, abs=0.01)
    assert grasp.below_m == surface


def test_locate_in_depth_sees_nothing_on_a_bare_surface() -> None:
    depth = _depth((0, 0, -9, 0.001), 0.0)
    assert locate_in_depth(depth, Box(140, 150, 40, 40), K, MOUNT, 0.0) is None
    # A wrong surface height (the box lies on the floor, the map says a table) finds nothing.
    ball = (0.7, 0.0, 0.04, 0.04)
    assert locate_in_depth(_depth(ball), _box_of(ball), K, MOUNT, 0.75) is None


def test_locate_in_depth_keeps_the_nearest_thing_in_the_box() -> None:
    near, far = (0.7, 0.0, 0.04, 0.04), (1.1, 0.0, 0.04, 0.04)
    depth = np.minimum(_depth(near), _depth(far))
    box = _box_of(near)
    wide = Box(box.x, 0, box.w, box.y + box.h)  # reaches up to the far ball too
    grasp = locate_in_depth(depth, wide, K, MOUNT, 0.0)
    assert grasp is not None
    assert math.dist((grasp.x_m, grasp.y_m), near[:2]) < 0.015


@pytest.mark.parametrize("surface", [0.0, 0.45, 0.75])
def test_the_surface_round_a_fruit_is_found_in_its_box(surface: float) -> None:
    ball = (0.5 if surface else 0.7, 0.02, surface + 0.04, 0.04)
    depth = _depth(ball, surface)
    found = surface_in_depth(depth, _box_of(ball, surface, margin_px=12), K, MOUNT)
    assert found == pytest.approx(surface, abs=0.003)


def _scan(objects: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    angles = np.radians(np.arange(-90, 90.5, 0.5))
    ranges = np.full(angles.shape, np.inf, np.float32)
    for ox, oy, radius in objects:
        dx, dy = ox - MOUNT.lidar_forward_m, oy
        dist, bearing = math.hypot(dx, dy), math.atan2(dy, dx)
        hit = np.abs(angles - bearing) <= math.asin(radius / dist)
        ranges[hit] = np.minimum(ranges[hit], dist - radius)
    return ranges, angles


def test_locate_by_laser_puts_the_point_a_radius_behind_the_cut() -> None:
    ranges, angles = _scan([(0.5, 0.05, 0.04), (0.8, -0.2, 0.05)])
    grasp = locate_by_laser(ranges, angles, MOUNT, radius_m=0.04)
    assert grasp is not None and grasp.top_m is None and grasp.below_m == 0.0
    assert math.dist((grasp.x_m, grasp.y_m), (0.5, 0.05)) < 0.015


def test_locate_by_laser_ignores_what_is_far_or_to_the_side() -> None:
    ranges, angles = _scan([(1.2, 0.0, 0.04), (0.2, 0.4, 0.04)])
    assert locate_by_laser(ranges, angles, MOUNT) is None


def test_locate_by_laser_takes_no_flat_side_for_a_fruit() -> None:
    """A table's side 0.3 m ahead is near and ahead, but it goes on past the cluster."""
    angles = np.radians(np.arange(-90, 90.5, 0.5))
    with np.errstate(divide="ignore"):
        ranges = np.where(np.abs(angles) < 1.2, 0.3 / np.cos(angles), np.inf).astype(np.float32)
    assert locate_by_laser(ranges, angles, MOUNT) is None
