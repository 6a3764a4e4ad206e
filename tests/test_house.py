from sim_world.house import DEFAULT_HOUSE

ROBOT_RADIUS_M = 0.2


def test_four_named_rooms_with_alias():
    assert set(DEFAULT_HOUSE.room_names) == {"bedroom", "living room", "kitchen", "hall"}
    assert DEFAULT_HOUSE.resolve_room("Drawing  Room").name == "hall"
    assert DEFAULT_HOUSE.resolve_room("KITCHEN").name == "kitchen"
    assert DEFAULT_HOUSE.resolve_room("attic") is None


def test_every_room_has_a_table_and_there_is_furniture_to_localise_on():
    kinds = {f.kind for f in DEFAULT_HOUSE.furniture}
    assert {"table", "sofa", "cupboard", "box"} <= kinds
    for room in DEFAULT_HOUSE.room_names:
        assert any(f.room == room and f.is_support for f in DEFAULT_HOUSE.furniture), room


def test_doorways_are_wide_and_connect_every_room():
    assert all(d.width_m >= 0.8 for d in DEFAULT_HOUSE.doorways)
    linked = {frozenset(d.rooms) for d in DEFAULT_HOUSE.doorways}
    reached, frontier = {"hall"}, ["hall"]
    while frontier:
        here = frontier.pop()
        for pair in linked:
            if here in pair:
                (other,) = pair - {here}
                if other not in reached:
                    reached.add(other)
                    frontier.append(other)
    assert reached == set(DEFAULT_HOUSE.room_names)


def test_doorways_are_free_of_walls():
    for d in DEFAULT_HOUSE.doorways:
        cx, cy = d.opening.centre
        assert DEFAULT_HOUSE.obstacle_clearance_m(cx, cy) >= 0.45


def test_goals_and_corners_are_inside_their_room_and_clear_of_furniture():
    for room in DEFAULT_HOUSE.rooms:
        assert len(room.corners_xy_m) == 4
        for x, y in (room.goal_xy_m, *room.corners_xy_m):
            assert DEFAULT_HOUSE.room_at(x, y) is room
            clearance = DEFAULT_HOUSE.obstacle_clearance_m(x, y)
            assert clearance > ROBOT_RADIUS_M + 0.2, (room.name, x, y)
    start = DEFAULT_HOUSE.default_start
    assert DEFAULT_HOUSE.obstacle_clearance_m(start[0], start[1]) > ROBOT_RADIUS_M
