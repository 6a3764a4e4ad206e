"""House files: the shipped house round-trips, every bad file gets a one-line error."""

import tomllib

import pytest

from sim_world.house import DEFAULT_HOUSE
from sim_world.house_file import (
    SHIPPED_HOUSE,
    HouseError,
    house_from_dict,
    house_to_toml,
    load_house,
    write_house,
)
from sim_world.scenario import ScenarioError, load_scenario


def _shipped():
    return tomllib.loads(SHIPPED_HOUSE.read_text())


def test_the_shipped_house_is_its_file_and_writes_back_to_the_same_house(tmp_path):
    house = load_house(SHIPPED_HOUSE)
    assert house == DEFAULT_HOUSE
    assert len(house.walls) == 10 and len(house.doorways) == 4
    hall = house.room("hall")
    # The corners are computed: 0.8 m in from each corner where that is clear, as here.
    assert hall.corners_xy_m == ((0.8, 0.8), (4.2, 0.8), (4.2, 3.2), (0.8, 3.2))
    again = load_house(write_house(house, tmp_path / "again.toml"))
    assert again == house and house_to_toml(again) == house_to_toml(house)


def test_a_room_without_a_goal_gets_one_clear_of_its_furniture():
    data = _shipped()
    kitchen = next(r for r in data["rooms"] if r["name"] == "kitchen")
    del kitchen["goal"]
    data["furniture"].append({"kind": "box", "room": "kitchen", "box": [7.2, 1.7, 7.8, 2.3],
                              "height": 0.5})  # over the room's centre
    house = house_from_dict(data, "flat.toml")
    goal = house.room("kitchen").goal_xy_m
    assert house.obstacle_clearance_m(*goal) >= 0.45 and house.room_at(*goal).name == "kitchen"


def _broken(change):
    data = _shipped()
    change(data)
    return data


BAD = {
    "rooms overlap": (lambda d: d["rooms"][0].update(box=[0, 3.5, 5, 8]), r"rooms\[\d\]\.box"),
    "rooms leave a gap": (lambda d: d["rooms"][0].update(box=[0, 4, 4.5, 8]), "no gaps"),
    "a room too small": (lambda d: d["rooms"][2].update(box=[5, 0, 8, 4]) or d["rooms"].append(
        {"name": "pantry", "box": [8, 0, 10, 4]}), r"rooms\[4\]\.box: 2 m x 4 m"),
    "no hall": (lambda d: d["rooms"][3].update(name="study"), "no hall"),
    "a door on no shared wall": (lambda d: d["doors"][0].update(rooms=["hall", "living room"]),
                                 r"doors\[0\]\.rooms: .*share no wall"),
    "a door off the wall": (lambda d: d["doors"][0].update(at=[5.0, 3.9]), r"doors\[0\]\.at"),
    "a door to nowhere": (lambda d: d["doors"][0].update(rooms=["hall", "attic"]),
                          r"doors\[0\]\.rooms: no room 'attic'"),
    "rooms no door reaches": (lambda d: d.update(doors=d["doors"][2:3]), "no door leads"),
    "furniture outside its room": (lambda d: d["furniture"][0].update(room="kitchen"),
                                   r"furniture\[0\]\.box: is not inside the kitchen"),
    "furniture across a door": (lambda d: d["furniture"].append(
        {"kind": "box", "room": "hall", "box": [4.5, 1.8, 4.9, 2.2], "height": 0.4}),
        r"furniture\[\d+\]\.box: stands across the door"),
    "furniture on furniture": (lambda d: d["furniture"].append(
        {"kind": "box", "room": "hall", "box": [2.2, 0.2, 2.6, 0.6], "height": 0.4}),
        r"overlaps furniture\[\d+\]"),
    "an unknown kind": (lambda d: d["furniture"][0].update(kind="piano"), "allowed: table"),
    "an unknown key": (lambda d: d.update(roof="flat"), "roof: unknown key"),
    "a goal in furniture": (lambda d: d["rooms"][3].update(goal=[2.5, 0.45]),
                            r"rooms\[3\]\.goal"),
    "a closed-off corner": (lambda d: d["furniture"].append(
        {"kind": "cupboard", "room": "living room", "box": [8.5, 4.05, 8.6, 7.95],
         "height": 1.0}), r"cannot be reached"),
    "a width that is no number": (lambda d: d["doors"][0].update(width="wide"),
                                  r"doors\[0\]\.width: is 'wide'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_house_gets_one_line_naming_file_and_key(case):
    change, pattern = BAD[case]
    with pytest.raises(HouseError, match=pattern) as e:
        house_from_dict(_broken(change), "flat.toml")
    message = str(e.value)
    assert message.startswith("flat.toml: ") and "\n" not in message


def test_a_scenario_names_its_house_relative_to_itself(tmp_path):
    data = _shipped()
    data["name"] = "long-flat"
    data["furniture"] = [f for f in data["furniture"] if f["room"] != "kitchen"]
    text = house_to_toml(house_from_dict(data, "x"))
    (tmp_path / "houses").mkdir()
    (tmp_path / "houses" / "flat.toml").write_text(text)
    (tmp_path / "s.toml").write_text(
        'house = "houses/flat.toml"\n[[objects]]\nkind = "apple"\nvariant = "red"\n'
        'room = "kitchen"\n[command]\ntext = "get me an apple from the kitchen"\n')
    scenario = load_scenario(tmp_path / "s.toml")
    assert scenario.layout.name == "long-flat" and not any(
        f.room == "kitchen" for f in scenario.layout.furniture)
    (tmp_path / "t.toml").write_text('house = "houses/none.toml"\n')
    with pytest.raises(ScenarioError, match=r"t\.toml: house: .*none\.toml: no such file"):
        load_scenario(tmp_path / "t.toml")
    (tmp_path / "houses" / "bad.toml").write_text(house_to_toml(DEFAULT_HOUSE).replace(
        "box = [0, 4, 5, 8]", "box = [0, 3, 5, 8]"))
    (tmp_path / "u.toml").write_text('house = "houses/bad.toml"\n')
    with pytest.raises(ScenarioError, match=r"bad\.toml: rooms\[\d\]\.box: overlaps"):
        load_scenario(tmp_path / "u.toml")
