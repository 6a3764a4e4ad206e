"""Behaviours tick by tick against a fake robot (no simulator, no models)."""

import dataclasses
import math

import cv2
import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.approach import ApproachConfig, StopReason, unzoom
from behaviours.navigate import FollowPath
from behaviours.report import SimTimeout
from behaviours.search import NextPlace, PlanSearch, RotateScan
from behaviours.sensors import Camera2BB
from executive.tree import TreeConfig, align_and_approach, create_root
from navigation.detour import Side
from navigation.search_places import PlaceKind, SearchPlace
from navigation.stall import StallConfig
from perception.colours import lab_histogram, object_mask
from perception.geometry import Extent
from perception.matcher import Candidate, Imagined, Match, MatchConfig, imagined_colours
from perception.proposals import Box
from sim_world.house import DEFAULT_HOUSE, Box2D
from tests.fakes import FakeRobot

OBJECT_XY = (3.0, 0.0)
OBJECT_RADIUS_M = 0.1
OBJECT = (*OBJECT_XY, OBJECT_RADIUS_M)
FX = 160 / math.tan(math.radians(40))


class StubSimilarity:
    """Scores a crop by its share of orange pixels (the real model is tested elsewhere)."""

    def similarity_to_features(self, reference, crops):
        out = []
        for crop in crops:
            r, g, b = (crop[..., i].astype(int) for i in range(3))
            out.append(float(((r > 180) & (g > 80) & (g < 170) & (b < 80)).mean()) * 1.5)
        return np.array(out, np.float32)


def _orange_at(robot, radius_m=OBJECT_RADIUS_M, xy=OBJECT_XY, hidden_within_m=0.0):
    """Frames with an orange disc where an object at ``xy`` would appear, if in view.

    Within ``hidden_within_m`` of the robot it is out of view (under the camera).
    """
    def render(yaw, zoom):
        frame = np.full((240, 320, 3), (120, 120, 125), np.uint8)
        dx, dy = xy[0] - robot.x, xy[1] - robot.y
        bearing = math.remainder(math.atan2(dy, dx) - yaw, math.tau)
        if abs(bearing) < math.radians(38) / zoom and math.hypot(dx, dy) > hidden_within_m:
            u = int(160 - FX * zoom * math.tan(bearing))
            radius = int(min(40, FX * radius_m / max(0.3, math.hypot(dx, dy))) * zoom)
            cv2.circle(frame, (u, round(120 + 30 * zoom)), radius, (235, 130, 20), -1)
        return frame
    return render


def _blackboard():
    bb = py_trees.blackboard.Client(name="test")
    for key in (keys.POSE, keys.ODOMETRY, keys.REFERENCE, keys.SIMILARITY, keys.SCAN,
                keys.CAMERA, keys.MATCH, keys.TIME_S, keys.PATH, keys.PLANNER, keys.REJECTED,
                keys.SIGHTING, keys.PLACE, keys.PLACES, keys.ROOM, keys.DETOUR, keys.STOP,
                keys.OUTCOME, keys.TRACK):
        bb.register_key(key, access=Access.WRITE)
    disc = np.full((64, 64, 3), (200, 200, 205), np.uint8)
    cv2.circle(disc, (32, 32), 20, (235, 130, 20), -1)
    bb.set(keys.REFERENCE, Imagined(imagined_colours([disc]), np.zeros((1, 1280), np.float32),
                                    lab_histogram(disc, object_mask(disc)[0])[None],
                                    StubSimilarity()))
    bb.set(keys.SIMILARITY, StubSimilarity())
    bb.set(keys.TIME_S, 0.0)
    return bb


def _tick(behaviour, robot, bb, camera=None):
    """One control period: sensors to the blackboard, tick, advance the fake."""
    bb.set(keys.POSE, np.array([robot.x, robot.y, robot.yaw]))
    bb.set(keys.ODOMETRY, robot.odometry())
    bb.set(keys.SCAN, robot.scan())
    bb.set(keys.TIME_S, robot.t)
    if camera is not None:
        camera.tick_once()
    behaviour.tick_once()
    robot.step()
    return behaviour.status


def _match_the_orange_in_view(robot, bb):
    """The search's match: the orange disc's box in the robot's current frame."""
    ys, xs = np.nonzero(robot.camera().rgb[..., 0] > 200)
    box = Box(int(xs.min()), int(ys.min()), int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1)
    bb.set(keys.MATCH, Match(Candidate(box, 0.9, 0.9), 1.0, 0.0, 320, 240))


def _run(behaviour, robot, bb, ticks):
    """Set up and tick until it ends (or ``ticks`` run out); the statuses it went through."""
    behaviour.setup(robot=robot)
    camera = Camera2BB()
    camera.setup(robot=robot)
    return [_tick(behaviour, robot, bb, camera) for _ in range(ticks)
            if behaviour.status not in (Status.SUCCESS, Status.FAILURE)]


def test_camera_renders_only_when_asked():
    robot = FakeRobot()
    camera = Camera2BB()
    camera.setup(robot=robot)
    bb = py_trees.blackboard.Client(name="asker")
    bb.register_key(keys.CAMERA_REQUEST, access=Access.WRITE)
    bb.register_key(keys.CAMERA, access=Access.READ)
    camera.tick_once()
    assert bb.get(keys.CAMERA) is None and robot.renders == []
    bb.set(keys.CAMERA_REQUEST, 2.0)
    camera.tick_once()
    assert bb.get(keys.CAMERA).intrinsics.hfov_deg < 50 and robot.renders == [2.0]
    camera.tick_once()  # the request was used up
    assert bb.get(keys.CAMERA) is None and robot.renders == [2.0]


def _rotate_scan(robot, bb, whole_turn=False):
    scan = RotateScan(1.0, 0.5, MatchConfig(threshold=0.5), whole_turn=whole_turn)
    scan.setup(robot=robot)
    camera = Camera2BB()
    camera.setup(robot=robot)
    return scan, camera


def test_rotate_scan_stops_on_the_tick_a_frame_matches():
    robot = FakeRobot(objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    robot.yaw = math.pi  # the object is behind the robot
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(200)
                if scan.status != Status.SUCCESS]
    assert statuses[-1] == Status.SUCCESS and set(statuses[:-1]) == {Status.RUNNING}
    match = bb.get(keys.MATCH)
    assert isinstance(match, Match) and match.candidate.score >= 0.5
    # It turned about half a turn, no more than the camera's half angle past the object.
    assert 0.5 * math.pi < scan.turned_rad < 1.5 * math.pi
    assert robot.commands[-1] == (0.0, 0.0)


def test_a_turn_asks_again_for_a_lost_frame_and_holds_until_it_comes():
    class Flickering(FakeRobot):
        """Every other frame is lost; the headings of those that come are kept."""

        def __init__(self):
            super().__init__()
            self.calls, self.seen = 0, []

        def camera(self, zoom=1.0):
            self.calls += 1
            if self.calls % 2:
                return None
            self.seen.append(self.yaw)
            return super().camera(zoom)

    robot = Flickering()
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn=True)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(400)
                if scan.status in (Status.INVALID, Status.RUNNING)]
    assert statuses[-1] == Status.FAILURE and scan.lost_frames >= 10
    gaps = np.abs(np.remainder(np.diff(np.unwrap(robot.seen)) + math.pi, math.tau) - math.pi)
    assert gaps.max() <= 3 * 0.05 + 1e-6  # a frame every third tick of the turn, as unflickered


def test_a_turn_scores_only_the_frames_it_asked_for():
    # The magnified turn starts in the tick the plain one ended, whose plain frame is still
    # on the blackboard: matched there, the box would be recorded as a magnified one.
    robot = FakeRobot(objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    camera = Camera2BB()
    camera.setup(robot=robot)
    plain = robot.camera()
    bb.set(keys.CAMERA, plain)
    bb.set(keys.POSE, np.array([robot.x, robot.y, robot.yaw]))
    bb.set(keys.ODOMETRY, robot.odometry())
    bb.set(keys.SCAN, robot.scan())
    scan = RotateScan(2.0, 0.5, MatchConfig(threshold=0.5), whole_turn=False)
    scan.setup(robot=robot)
    scan.tick_once()
    assert scan.status == Status.RUNNING
    robot.step()
    statuses = [_tick(scan, robot, bb, camera) for _ in range(100)
                if scan.status != Status.SUCCESS]
    assert statuses[-1] == Status.SUCCESS
    match = bb.get(keys.MATCH)
    _, xs = np.nonzero(plain.rgb[..., 0] > 200)
    assert match.zoom == 2.0 and match.candidate.box.w > 1.6 * (np.ptp(xs) + 1)


def test_a_turn_is_measured_on_the_odometry_not_the_jumping_localiser():
    # The localiser's heading jumps by 2.5 rad and back while the robot turns in place;
    # counted as turning, that ended turns after a few frames.
    robot = FakeRobot()
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn=True)
    turned = 0.0
    for tick in range(400):
        jump = 2.5 if 20 <= tick < 30 else 0.0
        bb.set(keys.POSE, np.array([robot.x, robot.y, robot.yaw + jump]))
        bb.set(keys.ODOMETRY, robot.odometry())
        bb.set(keys.SCAN, robot.scan())
        camera.tick_once()
        scan.tick_once()
        turned += abs(robot.w) * robot.dt_s
        robot.step()
        if scan.status == Status.FAILURE:
            break
    assert scan.status == Status.FAILURE
    assert turned == pytest.approx(2 * math.pi, abs=0.1)


WEAK, STRONG = 0.1, 0.2


def _two_fruits(robot, monkeypatch):
    """A weak match at heading 1.0 rad and a strong one at -2.0 rad, seen within 0.3 rad, the
    laser reading both 2 m away."""
    import behaviours.search as search

    fruits = {1.0: (0.55, WEAK), -2.0: (0.9, STRONG)}  # colour_ratio tags which is which

    def fake_score_frame(rgb, reference, config, extent_of):
        out = []
        for heading, (score, tag) in fruits.items():
            off = math.remainder(heading - robot.yaw, math.tau)
            if abs(off) < 0.3:  # in view, at its bearing in the frame
                u = 160 - FX * math.tan(off)
                out.append(Candidate(Box(round(u) - 15, 100, 30, 30), tag,
                                     score * (1 - abs(off)), extent=Extent(2.0, 0.1, 0.1)))
        return sorted(out, key=lambda c: -c.score)

    monkeypatch.setattr(search, "score_frame", fake_score_frame)


@pytest.mark.parametrize("whole_turn", [False, True])
def test_rotate_scan_takes_the_first_or_the_best_match_of_the_turn(monkeypatch, whole_turn):
    robot = FakeRobot()
    _two_fruits(robot, monkeypatch)
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(400)
                if scan.status not in (Status.SUCCESS, Status.FAILURE)]
    assert statuses[-1] == Status.SUCCESS
    match = bb.get(keys.MATCH)
    if not whole_turn:  # the weak one comes first, turning left from 0
        assert match.candidate.colour_ratio == WEAK and scan.turned_rad < 1.5
        return
    # The whole turn, then back to face the strong one, taken from a frame there.
    assert match.candidate.colour_ratio == STRONG and match.candidate.score > 0.85
    assert abs(match.candidate.box.centre[0] - 160) < 10
    assert scan.turned_rad >= math.tau and abs(math.remainder(robot.yaw + 2.0, math.tau)) < 0.1
    assert robot.commands[-1] == (0.0, 0.0)


def _turn_then_score_with(monkeypatch, rescore):
    """A whole turn past the two fruits; from the way back on, ``rescore(real_scores)``."""
    import behaviours.search as search

    robot = FakeRobot()
    _two_fruits(robot, monkeypatch)
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn=True)
    real = search.score_frame
    for _ in range(400):
        if scan.status in (Status.SUCCESS, Status.FAILURE):
            break
        if scan.turned_rad >= math.tau:
            monkeypatch.setattr(search, "score_frame", lambda *a: rescore(real(*a)))
        _tick(scan, robot, bb, camera)
    return scan, robot, bb


def test_rotate_scan_fails_when_the_best_match_is_not_seen_again(monkeypatch):
    scan, robot, bb = _turn_then_score_with(monkeypatch, lambda scores: [])  # gone
    assert scan.status == Status.FAILURE and bb.get(keys.MATCH) is None
    assert scan.best is not None and scan.turned_rad >= math.tau
    assert robot.commands[-1] == (0.0, 0.0)


@pytest.mark.parametrize(("y", "matched"), [(100, True), (215, False)])
def test_rotate_scan_matches_no_box_the_frame_s_border_cuts(monkeypatch, y, matched):
    # One strong box at heading 1.0 rad; at y = 215 its 30 pixels reach the frame's bottom.
    import behaviours.search as search

    robot = FakeRobot()

    def fake_score_frame(rgb, reference, config, extent_of):
        off = math.remainder(1.0 - robot.yaw, math.tau)
        if abs(off) >= 0.3:
            return []
        u = 160 - FX * math.tan(off)
        return [Candidate(Box(round(u) - 15, y, 30, 30), 0.5, 0.9, extent=Extent(2.0, 0.1, 0.1))]

    monkeypatch.setattr(search, "score_frame", fake_score_frame)
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn=True)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(300)
                if scan.status not in (Status.SUCCESS, Status.FAILURE)]
    assert statuses[-1] == (Status.SUCCESS if matched else Status.FAILURE)
    assert (bb.get(keys.MATCH) is not None) == matched


def test_a_best_match_not_seen_again_is_left_as_a_sighting_in_the_map(monkeypatch):
    scan, _, bb = _turn_then_score_with(monkeypatch, lambda scores: [])  # gone on return
    assert scan.status == Status.FAILURE
    x, y = bb.get(keys.SIGHTING)
    # The strong fruit, at heading -2.0 rad 2 m from where the robot turned (the origin).
    assert math.hypot(x, y) == pytest.approx(2.0, abs=0.05)
    assert math.atan2(y, x) == pytest.approx(-2.0, abs=0.1)


def _next_place(places, sighting=None, last=None, rejected=(), pose=(0.0, 0.0, 0.0)):
    bb = _blackboard()
    nxt = NextPlace()
    bb.set(keys.MATCH, None)
    bb.set(keys.PLACES, list(places))
    bb.set(keys.SIGHTING, sighting)
    bb.set(keys.PLACE, last)
    bb.set(keys.REJECTED, list(rejected))
    bb.set(keys.POSE, np.array(pose))
    nxt.tick_once()
    return nxt, bb


CORNER = SearchPlace(PlaceKind.CORNER, (2.0, 2.0), 0.2, "corner 1")


def test_a_sighting_is_looked_at_next_from_short_of_it_and_once():
    nxt, bb = _next_place([CORNER], sighting=(4.0, 3.0), pose=(1.0, -1.0, 0.0))
    assert nxt.status == Status.SUCCESS
    place = bb.get(keys.PLACE)  # 1 m short on the line from the robot: (3.4, 2.2)
    assert place.kind is PlaceKind.SIGHTING and place.xy_m == pytest.approx((3.4, 2.2))
    assert bb.get(keys.SIGHTING) is None and bb.get(keys.PLACES) == [CORNER]  # taken: once
    nxt.tick_once()
    assert nxt.status == Status.SUCCESS and bb.get(keys.PLACE) == CORNER
    nxt.tick_once()
    assert nxt.status == Status.FAILURE and bb.get(keys.PLACE) == CORNER  # none left
    # By a place the approach lost a match at, or left by a sighting's own turns: not visited.
    for kwargs in ({"rejected": [(4.1, 3.0)]},
                   {"last": SearchPlace(PlaceKind.SIGHTING, (1.0, 1.0), 0.3, "s")}):
        nxt, bb = _next_place([CORNER], sighting=(4.0, 3.0), **kwargs)
        assert nxt.status == Status.SUCCESS and bb.get(keys.PLACE) == CORNER


def test_the_search_queue_starts_here_then_tours_the_corners_and_stops_at_a_match():
    bb = _blackboard()
    bb.set(keys.ROOM, "kitchen")
    plan = PlanSearch(DEFAULT_HOUSE)
    plan.tick_once()
    room = DEFAULT_HOUSE.room("kitchen")
    places = bb.get(keys.PLACES)
    assert plan.status == Status.SUCCESS and places[0].kind is PlaceKind.HERE
    corners = [p.xy_m for p in places[1:]]
    assert sorted(corners) == sorted(room.corners_xy_m)
    assert math.dist(corners[0], room.goal_xy_m) == min(math.dist(c, room.goal_xy_m)
                                                        for c in room.corners_xy_m)
    nxt = NextPlace()
    bb.set(keys.MATCH, Match(Candidate(Box(0, 0, 4, 4), 0.9, 0.9), 1.0, 0.0, 320, 240))
    nxt.tick_once()
    assert nxt.status == Status.FAILURE and len(bb.get(keys.PLACES)) == 5


def test_rotate_scan_leaves_a_best_match_seen_again_under_the_threshold(monkeypatch):
    # From the way back on the strong fruit scores 0.9 * 0.52 = 0.47: 0.94 of the threshold,
    # a near miss; it is left as a sighting, not taken.
    scan, _, bb = _turn_then_score_with(monkeypatch, lambda scores: [
        dataclasses.replace(c, score=0.52 * c.score) for c in scores])
    assert scan.status == Status.FAILURE and bb.get(keys.MATCH) is None
    assert bb.get(keys.SIGHTING) is not None


def test_rotate_scan_takes_the_best_match_again_at_the_threshold(monkeypatch):
    scan, _, bb = _turn_then_score_with(monkeypatch, lambda scores: [
        dataclasses.replace(c, score=0.6 * c.score) for c in scores])  # 0.52 to 0.54
    assert scan.status == Status.SUCCESS and bb.get(keys.MATCH).candidate.colour_ratio == STRONG


@pytest.mark.parametrize("whole_turn", [False, True])
def test_rotate_scan_fails_after_a_full_turn_without_a_match(whole_turn):
    robot = FakeRobot()  # blank frames
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb, whole_turn)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(200)
                if scan.status not in (Status.SUCCESS, Status.FAILURE)]
    assert statuses[-1] == Status.FAILURE and Status.SUCCESS not in statuses
    turned = 0.5 * 0.1 * (len(statuses) - 1)
    assert math.tau <= turned < math.tau + 0.2
    assert robot.commands[-1] == (0.0, 0.0)


def test_rotate_scan_ignores_an_object_coloured_thing_the_laser_shows_too_large():
    # An orange disc as large as a 60 cm ball would be at 3 m, but nothing is where it
    # appears: the laser reads the wall 5 m away, at which range the disc is a metre across.
    robot = FakeRobot()
    robot.frames = _orange_at(robot, radius_m=0.3)
    robot.yaw = math.pi
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb)
    statuses = [_tick(scan, robot, bb, camera) for _ in range(200)
                if scan.status not in (Status.SUCCESS, Status.FAILURE)]
    assert statuses[-1] == Status.FAILURE and Status.SUCCESS not in statuses


def test_a_match_knows_its_place_and_a_rejected_place_is_not_matched_again():
    robot = FakeRobot(objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    robot.yaw = math.pi
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb)
    while scan.status != Status.SUCCESS:
        _tick(scan, robot, bb, camera)
    place = bb.get(keys.MATCH).position_xy
    # The laser reads the disc's near side; its centre is one radius further.
    assert place is not None and math.dist(place, OBJECT_XY) < 2 * OBJECT_RADIUS_M
    bb.set(keys.REJECTED, [place])
    again, camera = _rotate_scan(robot, bb)
    robot.yaw = math.pi
    statuses = [_tick(again, robot, bb, camera) for _ in range(200)
                if again.status not in (Status.SUCCESS, Status.FAILURE)]
    assert statuses[-1] == Status.FAILURE and Status.SUCCESS not in statuses


@pytest.mark.parametrize("commanded", ["study", "pantry", "hall"])
def test_a_box_placed_outside_the_commanded_room_is_not_matched(commanded):
    # The orange lies 0.5 m beyond the study's wall, in the pantry next door. The robot, at
    # the origin, is in the study; a pose estimate in the hall is a lost localiser's, which
    # cannot tell what is in the room.
    rooms = {"study": Box2D(-2.0, -2.0, 2.5, 2.0), "pantry": Box2D(2.5, -2.0, 5.0, 2.0),
             "hall": Box2D(-5.0, -2.0, -1.0, 2.0)}
    robot = FakeRobot(objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    robot.yaw = math.pi
    bb = _blackboard()
    bb.register_key(keys.ROOM, access=Access.WRITE)
    bb.set(keys.ROOM, commanded)
    scan = RotateScan(1.0, 0.5, MatchConfig(threshold=0.5), rooms=rooms)
    statuses = _run(scan, robot, bb, 400)
    if commanded in ("pantry", "hall"):
        assert statuses[-1] == Status.SUCCESS
        assert math.dist(bb.get(keys.MATCH).position_xy, OBJECT_XY) < 2 * OBJECT_RADIUS_M
    else:
        assert statuses[-1] == Status.FAILURE and Status.SUCCESS not in statuses
        assert scan.elsewhere > 0


def _approach(robot, bb, ticks=1500, **config):
    """The approach subtree (safe distance 0.3 m unless given) ticked until it ends; returns
    it, its statuses and the names of the nodes that ran."""
    stall = {k: config.pop(k) for k in list(config) if k.startswith("stall_")}
    approach_config = ApproachConfig(**{"safe_distance_m": 0.3, **config},
                                     stall=StallConfig(**{k[6:]: v for k, v in stall.items()}))
    root = align_and_approach(approach_config)
    for node in root.iterate():
        if hasattr(node, "robot"):
            node.setup(robot=robot)
    camera = Camera2BB()
    camera.setup(robot=robot)
    statuses, ran = [], set()
    for _ in range(ticks):
        statuses.append(_tick(root, robot, bb, camera))
        ran |= {n.name for n in root.iterate() if n.status in (Status.RUNNING, Status.SUCCESS)}
        if root.status in (Status.SUCCESS, Status.FAILURE):
            break
    return root, statuses, ran


def test_an_approach_that_loses_its_object_rejects_the_place():
    robot = FakeRobot()  # blank frames: the tracked thing is gone at once
    bb = _blackboard()
    bb.set(keys.MATCH, Match(Candidate(Box(150, 100, 20, 20), 0.9, 0.9), 1.0, 0.0, 320, 240,
                             (2.0, 1.0)))
    _root, statuses, ran = _approach(robot, bb, 50, reacquire_frames=3)
    assert statuses[-1] == Status.FAILURE and "DriveRound" not in ran
    assert bb.get(keys.REJECTED) == [(2.0, 1.0)] and bb.get(keys.DETOUR) is None


def test_a_preempted_rotation_is_invalid_and_has_stopped_the_wheels():
    robot = FakeRobot()
    bb = _blackboard()
    scan, camera = _rotate_scan(robot, bb)
    for _ in range(5):
        _tick(scan, robot, bb, camera)
    assert scan.status == Status.RUNNING and robot.w > 0
    scan.stop(Status.INVALID)
    assert scan.status == Status.INVALID and robot.commands[-1] == (0.0, 0.0)


@pytest.mark.parametrize("side", [+1, -1])
def test_align_turns_towards_the_box_then_stops_at_the_safe_distance(side):
    robot = FakeRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    robot.yaw = side * math.radians(15)  # object to the right (+1) or left (-1)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb, 400)
    assert statuses[-1] == Status.SUCCESS and bb.get(keys.STOP).reason is StopReason.AT_OBJECT
    turns = [w for v, w in robot.commands if v == 0.0 and w != 0.0]
    assert turns and all(np.sign(w) == -side for w in turns[:3])  # right: clockwise
    assert abs(math.remainder(robot.yaw, math.tau)) < math.radians(6)
    assert 0.2 <= OBJECT_XY[0] - robot.x - 0.05 <= 0.32
    assert robot.commands[-1] == (0.0, 0.0) and "DriveRound" not in ran


def test_an_obstacle_in_front_of_the_object_is_driven_round_not_taken_for_it():
    # A small orange 3 m ahead; something low on the floor 0.8 m ahead, in the laser's plane
    # and not in the picture. The laser stops the approach at it, where the orange's box is
    # a few pixels: that is not the orange, so the robot goes round and on to the orange.
    obstacle = (0.8, 0.0, 0.05)
    robot = FakeRobot(objects=(OBJECT, obstacle))
    robot.frames = _orange_at(robot, radius_m=0.06)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb)
    assert statuses[-1] == Status.SUCCESS and bb.get(keys.DETOUR).back_m == 0.0
    assert {"DriveRound", "TurnOut", "DriveOut", "DrivePast", "FaceObject",
            "DriveToBox again"} <= ran and "BackUp" in ran
    assert math.dist((robot.x, robot.y), OBJECT_XY) < OBJECT_RADIUS_M + 0.45
    assert robot.commands[-1] == (0.0, 0.0)


def test_an_obstacle_beside_the_line_of_approach_is_driven_round():
    # An orange 1.4 m ahead, large enough in pixels that its size alone allows it to be
    # at the stop; a post's corner just right of the line 0.55 m on stops the laser's
    # beams straight ahead while the beams through the orange's box pass it.
    near = (1.4, 0.0, OBJECT_RADIUS_M)
    robot = FakeRobot(objects=(near, (0.55, -0.05, 0.03)))
    robot.frames = _orange_at(robot, xy=near[:2])
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb)
    assert statuses[-1] == Status.SUCCESS and bb.get(keys.DETOUR).side is Side.LEFT
    assert "DriveToBox again" in ran
    assert math.dist((robot.x, robot.y), near[:2]) < OBJECT_RADIUS_M + 0.45


def test_a_stop_at_the_object_itself_is_no_obstacle():
    # The same stop distance with the orange's box as large as an orange there: no detour.
    robot = FakeRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb, 400)
    assert statuses[-1] == Status.SUCCESS and bb.get(keys.DETOUR) is None
    assert "DriveRound" not in ran
    assert 0.2 <= OBJECT_XY[0] - robot.x - 0.05 <= 0.32


def test_the_last_stretch_by_laser_keeps_a_fruit_slipping_out_of_the_beams_ahead():
    # The camera sees the fruit on the line (its mount 8 cm out); the laser sees it 8 cm to
    # the left, and the fruit drops out of the picture within 0.6 m. On the beams straight
    # ahead alone it slips out of the laser's view at about 0.25 m and is lost.
    xy = (1.5, 0.0)
    robot = FakeRobot(objects=((1.5, 0.08, 0.05),))
    robot.frames = _orange_at(robot, radius_m=0.05, xy=xy, hidden_within_m=0.6)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, _ran = _approach(robot, bb, safe_distance_m=0.15)
    assert statuses[-1] == Status.SUCCESS and bb.get(keys.STOP).reason is StopReason.BY_LASER
    assert math.dist((robot.x, robot.y), (1.5, 0.08)) - 0.05 <= 0.16
    assert robot.commands[-1] == (0.0, 0.0)


def test_a_magnified_match_is_tracked_from_the_first_plain_frame():
    # The search's magnified frame is still on the blackboard in the tick the approach
    # starts; the box carried to plain coordinates must not start the tracker on it.
    robot = FakeRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    robot.yaw = math.radians(4)
    bb = _blackboard()
    zoomed = robot.camera(zoom=2.0)
    ys, xs = np.nonzero(zoomed.rgb[..., 0] > 200)
    box = Box(int(xs.min()), int(ys.min()), int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1)
    camera = Camera2BB()
    camera.setup(robot=robot)
    bb.set(keys.MATCH, Match(Candidate(box, 0.9, 0.9), 2.0, zoomed.stamp_s, 320, 240))
    bb.set(keys.CAMERA, zoomed)
    root = align_and_approach(ApproachConfig(safe_distance_m=0.3))
    for node in root.iterate():
        if hasattr(node, "robot"):
            node.setup(robot=robot)
    start = next(n for n in root.iterate() if n.name == "StartTrack")
    root.tick_once()  # the tick the search succeeded in, its frame still there
    robot.step()
    assert start.status == Status.RUNNING and bb.get(keys.TRACK) is None
    _tick(root, robot, bb, camera)
    assert start.status == Status.SUCCESS
    plain = camera.bb.get(keys.CAMERA).rgb
    ys, xs = np.nonzero(plain[..., 0] > 200)
    x, y = bb.get(keys.TRACK).box.centre
    assert abs(x - xs.mean()) < 3 and abs(y - ys.mean()) < 3


def test_a_magnified_box_maps_back_about_the_centre():
    assert unzoom(Box(160, 120, 40, 20), 2.0, 320, 240) == Box(160, 120, 20, 10)
    assert unzoom(Box(0, 0, 40, 40), 2.0, 320, 240) == Box(80, 60, 20, 20)


def test_sim_timeout_fails_a_running_child_after_simulated_time():
    bb = _blackboard()
    child = py_trees.behaviours.Running(name="forever")
    timeout = SimTimeout(child, 2.0)
    statuses = []
    for t in np.arange(0.0, 2.5, 0.5):
        bb.set(keys.TIME_S, float(t))
        timeout.tick_once()
        statuses.append(timeout.status)
    assert statuses == [Status.RUNNING] * 4 + [Status.FAILURE]
    assert child.status == Status.INVALID


def test_follow_path_preempted_stops_the_wheels():
    robot = FakeRobot()
    bb = _blackboard()

    class Stack:
        from navigation.pure_pursuit import FollowerConfig
        follower = FollowerConfig()

    bb.set(keys.PLANNER, Stack())
    bb.set(keys.PATH, np.array([[0.0, 0.0], [2.0, 0.0]]))
    follow = FollowPath()
    follow.setup(robot=robot)
    for _ in range(10):
        _tick(follow, robot, bb)
    assert follow.status == Status.RUNNING and robot.v > 0
    follow.stop(Status.INVALID)
    assert follow.status == Status.INVALID and robot.commands[-1] == (0.0, 0.0)


def test_a_pose_the_planner_cannot_start_from_fails_the_plan_instead_of_the_mission():
    # A lost localiser's estimate inside a wall: the planner raises, the behaviours fail.
    from behaviours.navigate import PlanPath
    from navigation.astar import PlanError
    from navigation.pure_pursuit import FollowerConfig

    class Stack:
        follower = FollowerConfig()
        revision = 0

        def smoothed_path(self, start, goal):
            raise PlanError("start (4.04, 3.95) m is in an obstacle with no free cell within "
                            "0.3 m")

        def blocked_ahead(self, path, here):
            return True

    robot, bb, stack = FakeRobot(), _blackboard(), Stack()
    bb.register_key(keys.GOAL_ADJUSTED, access=Access.WRITE)
    bb.set(keys.GOAL_ADJUSTED, (3.0, 0.0))
    bb.set(keys.PLANNER, stack)
    bb.set(keys.PATH, np.array([[9.0, 9.0]]))
    plan = PlanPath()
    assert _tick(plan, robot, bb) == Status.FAILURE and bb.get(keys.PATH) is None
    bb.set(keys.PATH, np.array([[0.0, 0.0], [3.0, 0.0]]))
    follow = FollowPath()
    follow.setup(robot=robot)
    assert _tick(follow, robot, bb) == Status.RUNNING
    stack.revision = 1  # the laser marked something on the rest of the path
    assert _tick(follow, robot, bb) == Status.FAILURE and robot.commands[-1] == (0.0, 0.0)


def test_the_tree_has_every_phase_once():
    root = create_root(DEFAULT_HOUSE, TreeConfig())
    names = [b.name for b in root.iterate()]
    for name in ("Sensors2BB", "Camera2BB", "Localise", "Transcribe", "ParseCommand",
                 "StartImagine", "Imagine",
                 "SampleGoal GoToRoom", "PlanPath GoToRoom", "FollowPath GoToRoom",
                 "PlanSearch", "NextPlace", "RotateScan", "RotateScan x2", "CornerTour",
                 "AlignAndApproach", "StartTrack", "AlignOnBox", "DriveToBox", "LastStretch",
                 "DriveRound", "BackUp", "TurnOut", "DriveOut", "LookForObject", "InReach",
                 "PlanReach", "GoToSide", "DriveIn", "InReachNow", "Report"):
        assert names.count(name) == 1, name
    assert len(names) == len(set(names))  # events and snapshots name each node unambiguously
    scans = [b for b in root.iterate() if isinstance(b, RotateScan)]
    room = DEFAULT_HOUSE.room("kitchen")
    assert len(scans) == 2 and all(s.rooms is not None and s.rooms["kitchen"] == room.bounds
                                   for s in scans)
    imagine = next(b for b in create_root(DEFAULT_HOUSE, TreeConfig(imagine_pool=20)).iterate()
                   if b.name == "StartImagine")
    assert (imagine.count, imagine.pool) == (4, 20)
    with pytest.raises(ValueError, match=r"imagine_pool 3: allowed 4\.\.64"):
        TreeConfig(imagine_pool=3)


def test_conclude_names_the_timeout_that_ended_the_mission():
    from behaviours.report import Conclude

    bb = _blackboard()
    bb.register_key(keys.OUTCOME, access=Access.READ)
    steps = py_trees.composites.Sequence("Steps", memory=True, children=[
        py_trees.behaviours.Success(name="done"),
        SimTimeout(py_trees.behaviours.Running(name="forever"), 1.0, name="Timeout forever")])
    mission = py_trees.composites.Selector("Mission", memory=True,
                                           children=[steps, Conclude(steps)])
    for t in (0.0, 0.5, 1.0):
        bb.set(keys.TIME_S, t)
        mission.tick_once()
    assert mission.status == Status.SUCCESS
    outcome = bb.get(keys.OUTCOME)
    assert outcome.kind == "failed" and outcome.reason.startswith("Timeout forever: timed out")


def test_conclude_names_the_mission_limit_that_stopped_the_steps():
    from behaviours.report import Conclude

    bb = _blackboard()
    bb.register_key(keys.OUTCOME, access=Access.READ)
    steps = py_trees.composites.Sequence("Steps", memory=True, children=[
        py_trees.behaviours.Running(name="forever")])
    mission = py_trees.composites.Selector("Mission", memory=True, children=[
        SimTimeout(steps, 1.0, name="MissionLimit"), Conclude(steps)])
    for t in (0.0, 0.5, 1.0):
        bb.set(keys.TIME_S, t)
        mission.tick_once()
    assert bb.get(keys.OUTCOME).reason.startswith("MissionLimit: timed out")


def test_conclude_names_the_failure_that_ended_the_steps_not_a_loop_s_normal_end():
    from behaviours.report import Conclude

    bb = _blackboard()
    bb.register_key(keys.OUTCOME, access=Access.READ)
    loop_end = py_trees.decorators.FailureIsSuccess("Tour over", py_trees.behaviours.Failure(
        name="NextPlace"))
    steps = py_trees.composites.Sequence("Steps", memory=True, children=[
        loop_end, py_trees.behaviours.Failure(name="DriveToBox")])
    mission = py_trees.composites.Selector("Mission", memory=True,
                                           children=[steps, Conclude(steps)])
    mission.tick_once()
    assert bb.get(keys.OUTCOME).reason.startswith("DriveToBox")


def test_follow_path_blocked_marks_what_blocks_it_for_the_next_plan():
    # Something the map lacks sits 0.15 m ahead of the lidar: the follower's safety stop
    # holds the robot, and after the blocked limit the returns are marked on the planner.
    robot = FakeRobot(ahead_m=lambda x: 0.15)
    bb = _blackboard()

    class Stack:
        from navigation.pure_pursuit import FollowerConfig
        follower = FollowerConfig()
        def __init__(self):
            self.marked = []

        def mark_obstacles(self, points):
            self.marked.append(points)
            return len(points)

    stack = Stack()
    bb.set(keys.PLANNER, stack)
    bb.set(keys.PATH, np.array([[0.0, 0.0], [3.0, 0.0]]))
    follow = FollowPath(blocked_limit_s=1.0)
    follow.setup(robot=robot)
    statuses = [_tick(follow, robot, bb) for _ in range(30)
                if follow.status != Status.FAILURE]
    assert statuses[-1] == Status.FAILURE and "marked for the next plan" in follow.feedback_message
    points = stack.marked[-1]
    assert len(points) >= 5  # the beams ahead that read 0.15 m
    np.testing.assert_allclose(points.mean(axis=0), [0.17 + 0.15, 0.0], atol=0.03)


def test_marked_obstacles_reroute_the_plan_and_are_forgotten_by_the_next_run():
    from navigation.occupancy_grid import OccupancyGrid
    from navigation.stack import NavigationStack

    data = np.zeros((40, 80), np.int8)  # a 4 m x 2 m room at 5 cm
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    stack = NavigationStack(OccupancyGrid(data, 0.05, (0.0, 0.0)), np.random.default_rng(0))
    straight = stack.smoothed_path((0.5, 1.0), (3.5, 1.0))
    assert straight is not None and np.abs(straight[:, 1] - 1.0).max() < 0.05
    blob = np.array([(2.025 + dx, 1.025 + dy) for dx in (-0.05, 0, 0.05)
                     for dy in (-0.05, 0, 0.05)])  # nine cell centres
    assert stack.mark_obstacles(blob) == 9 and stack.mark_obstacles(blob) == 0
    around = stack.smoothed_path((0.5, 1.0), (3.5, 1.0))
    assert around is not None and np.abs(around[:, 1] - 1.0).max() > 0.25
    fresh = stack.with_new_localiser(np.random.default_rng(1))
    again = fresh.smoothed_path((0.5, 1.0), (3.5, 1.0))
    assert again is not None and np.abs(again[:, 1] - 1.0).max() < 0.05


class _StuckRobot(FakeRobot):
    """A fake whose base cannot pass a low fruit on the floor that no sensor sees.

    Its wheels, and so its odometry, go on with the commanded twist while the base is held.
    """

    def __init__(self, *args, blocker=(2.3, 0.0), reach_m=0.25, twist_radps=0.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.blocker, self.reach_m, self.twist_radps = blocker, reach_m, twist_radps
        self.odo = [0.0, 0.0, 0.0]

    def step(self) -> None:
        x, y = self.x, self.y
        ox, oy, oyaw = self.odo
        self.odo = [ox + self.v * math.cos(oyaw) * self.dt_s,
                    oy + self.v * math.sin(oyaw) * self.dt_s,
                    math.remainder(oyaw + self.w * self.dt_s, math.tau)]
        super().step()
        if math.dist((self.x, self.y), self.blocker) < self.reach_m:
            self.x, self.y = x, y  # held: the wheels slip
        elif self.v < 0.0 and math.dist((self.x, self.y), self.blocker) < self.reach_m + 0.3:
            # Backing off it, the base is swung round by what held it; the odometry misses it.
            self.yaw = math.remainder(self.yaw + self.twist_radps * self.dt_s, math.tau)

    def odometry(self):
        from sim_world.interface import Odometry

        return Odometry(*self.odo, self.v, self.w, self.t)


def test_a_robot_stalled_by_something_unseen_backs_off_and_drives_round():
    robot = _StuckRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb)
    plan = bb.get(keys.DETOUR)
    assert plan is not None and plan.back_m == pytest.approx(0.2)
    assert any(v < 0 for v, _ in robot.commands) and {"BackUp", "DriveToBox again"} <= ran
    assert statuses[-1] == Status.SUCCESS
    assert math.dist((robot.x, robot.y), OBJECT_XY) < OBJECT_RADIUS_M + 0.45


def test_a_robot_stalled_on_the_last_stretch_by_laser_stops_there():
    # Out of the camera's view 0.5 m from the orange, the base is held by something no sensor
    # sees: the laser's range stays, the wheels turn. It stops there, not at the timeout.
    robot = _StuckRobot(objects=(OBJECT,), blocker=(2.7, 0.0))
    robot.frames = _orange_at(robot, hidden_within_m=0.7)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb, ticks=300)
    stop = bb.get(keys.STOP)
    assert statuses[-1] == Status.SUCCESS and stop.reason is StopReason.STALLED
    assert 0.4 <= stop.range_m < 0.5 and "LastStretch" in ran
    assert robot.commands[-1] == (0.0, 0.0)


def test_a_detour_that_ends_facing_away_sweeps_for_the_object():
    # Backing off what held it, the base is swung 50 degrees round, which the odometry misses:
    # the detour, driven on the odometry, ends facing away, and the robot turns to find the
    # orange.
    robot = _StuckRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,),
                        twist_radps=0.9)
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)

    _root, statuses, ran = _approach(robot, bb)
    assert bb.get(keys.DETOUR).back_m > 0 and "LookForObject" in ran
    assert statuses[-1] == Status.SUCCESS
    assert math.dist((robot.x, robot.y), OBJECT_XY) < OBJECT_RADIUS_M + 0.45


def test_a_robot_stalled_again_with_no_detour_left_fails_soon():
    robot = _StuckRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,),
                        blocker=(1.2, 0.0), reach_m=0.9)  # too wide to drive round
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    root, statuses, _ran = _approach(robot, bb, stall_within_m=5.0)
    again = next(n for n in root.iterate() if n.name == "DriveToBox again")
    assert statuses[-1] == Status.FAILURE and again.status == Status.FAILURE
    assert robot.t < 30.0 and bb.get(keys.REJECTED) == []


def test_a_stall_far_from_the_laser_s_return_is_judged_on_the_whole_scan():
    # Held 2 m from the laser's return: no beam of the scan changes while the wheels turn. It
    # backs off, drives round and on to the orange.
    robot = _StuckRobot(ahead_m=lambda x: OBJECT_XY[0] - x - 0.05, objects=(OBJECT,),
                        blocker=(1.2, 0.0))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, ran = _approach(robot, bb, ticks=300)
    plan = bb.get(keys.DETOUR)
    assert plan is not None and plan.back_m > 0 and "BackUp" in ran
    assert plan.face_xy_m[0] >= 2.9  # the laser's return, 2 m on from the stall, or further
    assert statuses[-1] == Status.SUCCESS


def test_a_range_ahead_that_grows_as_the_robot_passes_something_is_no_stall():
    # Passing close by something, the range straight ahead jumps from it (0.35 m) to what is
    # beyond (0.93 m), which then comes nearer as the robot drives on.
    robot = FakeRobot(ahead_m=lambda x: 0.35 if x < 0.15 else 1.08 - x, objects=(OBJECT,))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, _ran = _approach(robot, bb, ticks=40)
    assert statuses[-1] == Status.RUNNING and robot.x > 0.5
    assert bb.get(keys.DETOUR) is None


def test_a_robot_driving_far_from_a_return_that_comes_no_nearer_is_not_stalled():
    # Steering along an oblique wall, the range straight ahead stays at 2.5 m while the robot
    # drives on; the walls round about show that it moves.
    robot = FakeRobot(ahead_m=lambda x: 2.5, objects=(OBJECT,), room=(-3.0, -2.0, 6.0, 2.5))
    robot.frames = _orange_at(robot)
    bb = _blackboard()
    _match_the_orange_in_view(robot, bb)
    _root, statuses, _ran = _approach(robot, bb, ticks=100)
    assert statuses[-1] == Status.RUNNING and robot.x > 1.0
    assert bb.get(keys.DETOUR) is None


def test_imagining_runs_in_the_background_and_is_collected_when_the_search_needs_it():
    from concurrent.futures import Future

    from behaviours.command import Imagine, StartImagine

    class SlowImaginer:
        def imagine(self, text, n, rng, pool=None):
            disc = np.full((64, 64, 3), (200, 200, 205), np.uint8)
            cv2.circle(disc, (32, 32), 20, (235, 130, 20), -1)
            return [disc] * n

    class Features(StubSimilarity):
        def features(self, images):
            return np.zeros((len(images), 1280), np.float32)

    bb = py_trees.blackboard.Client(name="test-imagine")
    for key in (keys.DESCRIPTION, keys.IMAGINE, keys.SIMILARITY, keys.IMAGES, keys.REFERENCE):
        bb.register_key(key, access=Access.WRITE)
    loading: Future = Future()  # the models, still loading
    bb.set(keys.DESCRIPTION, "fresh ripe orange")
    bb.set(keys.IMAGINE, loading)
    bb.set(keys.SIMILARITY, Features())
    start = StartImagine(count=3)
    start.tick_once()
    assert start.status == Status.SUCCESS  # not waiting for the models
    loading.set_result(SlowImaginer())
    collect = Imagine()
    collect.tick_once()
    assert collect.status == Status.SUCCESS
    assert len(bb.get(keys.IMAGES)) == 3 and bb.get(keys.REFERENCE).colours
