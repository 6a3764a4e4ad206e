"""Command parsing: the issue's examples, errors that list what is known, and properties."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.command import (
    FRESHNESS,
    HUES,
    OBJECTS,
    POLITENESS,
    REQUESTS,
    SHAPES,
    CommandError,
    object_of,
    parse_command,
)
from sim_world.house import DEFAULT_HOUSE

ROOMS = DEFAULT_HOUSE.room_aliases


@pytest.mark.parametrize(("text", "room", "description", "action"), [
    ("get me a fresh ripe orange from the kitchen", "kitchen", "fresh ripe orange", "fetch"),
    ("could you bring the yellow banana in the living room please", "living room",
     "yellow banana", "fetch"),
    ("throw away rotten orange from the kitchen", "kitchen", "rotten orange", "throw away"),
    ("fetch me a fresh red round apple from Hall", "hall", "fresh red round apple", "fetch"),
    ("Bring me an orange with a greenish tinge from the KITCHEN.", "kitchen",
     "orange with a greenish tinge", "fetch"),
    ("get me an apple with orange skin from the drawing room", "hall",
     "apple with orange skin", "fetch"),
    ("please fetch two bananas from the lounge", "living room", "two banana", "fetch"),
])
def test_the_commands_of_the_issue(text, room, description, action):
    command = parse_command(text, ROOMS)
    assert (command.room, command.description, command.action) == (room, description, action)
    assert command.kind in OBJECTS and command.kind in command.description


@pytest.mark.parametrize(("text", "message"), [
    ("get me an apple", r"no room in .*known rooms: bedroom, hall, kitchen, living room"),
    ("get me an apple from the garage", r"unknown room 'garage'.*known rooms: bedroom"),
    ("get me something from the kitchen", r"no object .*known objects: apple, orange, banana"),
    ("   ", r"the command is empty"),
    ("an apple from the kitchen or the bedroom", r"names 2 rooms \(bedroom, kitchen\); say one"),
    ("an apple from the hall" + "!" * 500, r"522 characters long; say it in at most 500"),
])
def test_bad_commands_say_what_is_known(text, message):
    with pytest.raises(CommandError, match=message) as caught:
        parse_command(text, ROOMS)
    assert "\n" not in str(caught.value)


def test_two_names_of_one_room_are_one_room():
    assert parse_command("an apple from the lounge, the living room", ROOMS).room == "living room"


def _cased(text, flips):
    return "".join(c.upper() if f else c for c, f in zip(text, flips, strict=False)) + \
        text[len(flips):]


@settings(max_examples=300, deadline=None)
@given(
    polite=st.sampled_from(("", *POLITENESS[:2])),
    request=st.sampled_from(REQUESTS),
    article=st.sampled_from(("", "a ", "an ", "the ")),
    attributes=st.lists(st.sampled_from(FRESHNESS + HUES + SHAPES), max_size=3),
    kind=st.sampled_from(OBJECTS),
    preposition=st.sampled_from(("from", "in", "at")),
    alias=st.sampled_from(sorted(ROOMS)),
    please=st.booleans(),
    flips=st.lists(st.booleans(), max_size=60),
)
def test_any_phrasing_gives_the_room_and_the_noun_phrase(polite, request, article, attributes,
                                                          kind, preposition, alias, please,
                                                          flips):
    phrase = " ".join([*attributes, kind])
    text = f"{polite} {request} {article}{phrase} {preposition} the {alias}"
    text = _cased(text + (" please" if please else ""), flips)
    command = parse_command(text, ROOMS)
    assert command.room == ROOMS[alias]
    assert command.description == phrase
    assert command.kind == kind


def test_the_object_of_a_description_is_its_noun_before_any_with_phrase():
    assert object_of("an orange with a greenish tinge") == "orange"
    assert object_of("an apple with orange skin") == "apple"
    assert object_of("the rotten bananas") == "banana"
    assert object_of("a red thing") is None
