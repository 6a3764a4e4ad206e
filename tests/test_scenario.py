import textwrap

import pytest

from executive.cli import main
from sim_world.scenario import ScenarioError, load_scenario, scenario_from_dict

GOOD = """
name = "t"
seed = 3
[[objects]]
kind = "apple"
variant = "green"
room = "kitchen"
[[objects]]
kind = "banana"
variant = "reddish"
room = "Drawing Room"
support = "table"
[command]
text = "get me a green apple from the kitchen"
[expect]
target = 0
"""


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_default_scenario_ships_and_validates():
    s = load_scenario()
    assert s.command_text and s.expect_target == 0
    assert [o.kind for o in s.placed][:1] == ["orange"]


def test_random_placement_follows_the_seed_and_respects_rooms(tmp_path):
    s = load_scenario(_write(tmp_path, GOOD))
    apple, banana = s.placed
    assert s.layout.room_at(apple.x_m, apple.y_m).name == "kitchen"
    assert banana.room == "hall" and banana.support_name == "hall table"
    assert banana.base_z_m == pytest.approx(0.5)
    again = load_scenario(_write(tmp_path, GOOD, "again.toml"))
    assert again.placed == s.placed
    moved = s.with_seed(4).placed
    assert (moved[0].x_m, moved[0].y_m) != (apple.x_m, apple.y_m)


BAD = {
    "malformed": ("name = [unclosed", "not valid TOML"),
    "unknown top key": ('colour = "red"', "colour: unknown key; allowed: name, seed"),
    "unknown object key": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nsize=3',
                           "objects[0].size: unknown key; allowed: kind, variant"),
    "unknown kind": ('[[objects]]\nkind="pear"\nvariant="red"\nroom="hall"',
                     "objects[0].kind: unknown value 'pear'; allowed: apple, orange, banana"),
    "unknown variant": ('[[objects]]\nkind="orange"\nvariant="blue"\nroom="hall"',
                        "objects[0].variant: unknown value 'blue'; allowed: fresh, greenish"),
    "unknown room": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="attic"',
                     "objects[0].room: unknown room 'attic'; allowed: bedroom, living room"),
    "outside room": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nposition=[7.0, 2.0]',
                     "objects[0].position: (7.00, 2.00) is outside the hall"),
    "overlapping": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nposition=[2.5, 2.0]\n'
                    '[[objects]]\nkind="orange"\nvariant="fresh"\nroom="hall"\n'
                    'position=[2.55, 2.0]',
                    "objects[1].position: (2.55, 2.00) overlaps objects[0]"),
    "in furniture": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nposition=[2.5, 0.45]',
                     "objects[0].position: (2.50, 0.45) is inside the hall table"),
    "not on a table": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nsupport="table"\n'
                       'position=[2.5, 2.0]', "is not on a table of the hall; allowed: hall table"),
    "bad support": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\nsupport="shelf"',
                    "objects[0].support: unknown value 'shelf'; allowed: floor, table"),
    "bad start": ("[robot]\nstart = [0.0, 0.0, 0.0]",
                  "robot.start: (0.0, 0.0) is not in free space"),
    "person outside": ("[person]\nposition = [12.0, 2.0]",
                       "person.position: [12, 2] is outside the house's outer walls"),
    "person in furniture": ("[person]\nposition = [1.0, 6.0]",
                            "person.position: [1, 6] is in or against a wall or furniture"),
    "person unknown key": ("[person]\nplace = [1.0, 1.0]", "person.place: unknown key"),
    "bad start shape": ("[robot]\nstart = [1.0, 1.0]", "robot.start: is [1.0, 1.0]; it must be 3"),
    "bad target": ('[expect]\ntarget = 3', "expect.target: is 3; allowed: an index"),
    "bad seed type": ('seed = "seven"', "seed: is 'seven'; it must be a int"),
    "both commands": ('[command]\ntext = "x"\naudio = "a.wav"', "command: give text or audio"),
    "unknown fault": ('[[faults]]\nkind = "teleport"\nat_s = 1.0',
                      "faults[0].kind: unknown value 'teleport'; allowed: kidnap, bump"),
    "fault key of another kind": ('[[faults]]\nkind = "bump"\nat_s = 1.0\nrate = 0.5',
                                  "faults[0].rate: unknown key; allowed: kind, at_s, dx_m"),
    "fault without a time": ('[[faults]]\nkind = "scan_dropout"', "faults[0].at_s: is missing"),
    "negative fault time": ('[[faults]]\nkind = "kidnap"\nat_s = -2.0',
                            "faults[0].at_s: is -2.0; give simulated seconds"),
    "rate above one": ('[[faults]]\nkind = "camera_dropout"\nat_s = 1.0\nrate = 1.5',
                       "faults[0].rate: is 1.5; allowed 0.01..1"),
    "moved object out of range": ('[[faults]]\nkind = "move_object"\nat_s = 1.0\nobject = 7\n'
                                  'position = [2.0, 2.0]', "faults[0].object: is 7; allowed"),
    "moved object into a wall": ('[[objects]]\nkind="apple"\nvariant="red"\nroom="hall"\n'
                                 '[[faults]]\nkind = "move_object"\nat_s = 1.0\nobject = 0\n'
                                 'position = [5.0, 0.5]', "faults[0].position: (5.0, 0.5) is not "
                                 "free floor"),
    "obstacle outside": ('[[obstacles]]\nsize = [1.0, 1.0, 1.0]\nposition = [12.0, 2.0]',
                         "obstacles[0].position: (12.0, 2.0) is outside the house"),
    "flat obstacle": ('[[obstacles]]\nsize = [1.0, 0.0, 1.0]\nposition = [2.0, 2.0]',
                      "obstacles[0].size: is [1.0, 0.0, 1.0]; each side must be above 0"),
    "unknown expected outcome": ('[expect]\noutcome = "lost"',
                                 "expect.outcome: unknown value 'lost'; allowed: fetched"),
}


def test_the_person_stands_where_the_file_says_or_at_the_robot_s_start(tmp_path):
    s = load_scenario(_write(tmp_path, GOOD + "[person]\nposition = [3.0, 2.5]\n"))
    assert s.person_xy == (3.0, 2.5)
    s = load_scenario(_write(tmp_path, GOOD + "[robot]\nstart = [1.0, 1.5, 90.0]\n"))
    assert s.person_xy == (1.0, 1.5)


def test_faults_and_obstacles_are_read_in_the_design_s_format(tmp_path):
    path = _write(tmp_path, GOOD + """
        [[obstacles]]
        size = [1.0, 0.3, 0.6]
        position = [7.5, 2.0]
        yaw = 30.0
        [[faults]]
        kind = "scan_dropout"
        at_s = 20.0
        duration_s = 5.0
        rate = 0.5
        [[faults]]
        kind = "kidnap"
        at_s = 30.0
        dx_m = 1.0
        dyaw_deg = 60.0
        [[faults]]
        kind = "wheel_slip"
        at_s = 40.0
        duration_s = 3.0
        factor = 0.3
    """.replace("\n        ", "\n"))
    s = load_scenario(path)
    assert s.obstacles[0].size_m == (1.0, 0.3, 0.6) and s.obstacles[0].yaw_deg == 30.0
    dropout, kidnap, slip = s.faults
    assert dropout.active(20.0) and dropout.active(24.9) and not dropout.active(25.0)
    assert dropout.rate == 0.5 and kidnap.dx_m == 1.0 and kidnap.dyaw_deg == 60.0
    assert not kidnap.active(30.0) and slip.factor == 0.3


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenarios_raise_one_line_errors_naming_file_and_key(case, tmp_path):
    text, expected = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert expected in message


@pytest.mark.parametrize("case", ["malformed", "unknown variant", "outside room", "overlapping"])
def test_bad_scenarios_exit_2_on_the_command_line_without_traceback(case, tmp_path, capsys):
    path = _write(tmp_path, BAD[case][0])
    code = main(["scene", "--scenario", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(path) in err and BAD[case][1].split(":")[0] in err


def test_missing_scenario_file(tmp_path, capsys):
    assert main(["scene", "--scenario", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err


def test_random_floor_fruit_keep_clear_of_the_robot_s_stops_and_the_doorways():
    import math

    from sim_world.house import DEFAULT_HOUSE

    for seed in range(6):
        for room in DEFAULT_HOUSE.rooms:
            scenario = scenario_from_dict({
                "name": "clear", "seed": seed,
                "objects": [{"kind": k, "variant": v, "room": room.name} for k, v in
                            (("apple", "red"), ("orange", "fresh"), ("banana", "yellow"))],
                "command": {"text": "get me an apple from the hall"}})
            for obj in scenario.placed:
                xy = (obj.x_m, obj.y_m)
                assert math.dist(xy, room.goal_xy_m) >= 1.0
                assert all(math.dist(xy, c) >= 0.6 for c in room.corners_xy_m)
                assert all(math.dist(xy, d.opening.centre) >= 1.2
                           for d in DEFAULT_HOUSE.doorways)


def test_random_floor_fruit_are_never_drawn_where_no_driveable_pose_reaches():
    """Generated house 1003's bed and wardrobe close off the bedroom's corner by the south
    wall: floor there is free, but no robot reaches it."""
    from sim_world.house_gen import generate_house

    house = generate_house(1003)
    pocket = (12.8, 13.9, 0.0, 0.68)  # x, x, y, y: between the bed, the wardrobe and the wall
    for seed in range(200, 230):
        scenario = scenario_from_dict({
            "name": "pocket", "seed": seed,
            "objects": [{"kind": k, "variant": v, "room": "bedroom"} for k, v in
                        (("apple", "green"), ("orange", "fresh"), ("banana", "yellow"))],
            "command": {"text": "get me a green apple from the bedroom"}}, layout=house)
        for obj in scenario.placed:
            assert not (pocket[0] < obj.x_m < pocket[1] and pocket[2] < obj.y_m < pocket[3]), (
                seed, obj.x_m, obj.y_m)
