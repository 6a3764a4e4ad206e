"""Command vocabulary and parsing: "get me a fresh ripe orange from the kitchen" -> room, object.

The vocabulary is data, shared by the parser and by the speech grammar
(:mod:`perception.speech`), so that anything the recogniser can hear the parser can read.
Rooms are not part of it: they belong to the house layout, and callers pass them as a
mapping from every name a person may use (aliases included, lower case) to the canonical
room name.

Parsing is deliberately plain (no language model): the room is the longest known room phrase
in the text, the object kind the last object word, the description what is left once the
request words ("could you", "bring me", "please", ...), the room clause and a leading article
are taken away. "an orange with a greenish tinge" keeps its tinge; "throw away" is an action
like "fetch".
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

OBJECTS: tuple[str, ...] = ("apple", "orange", "banana")
"""Object kinds the robot knows (singular)."""

REQUESTS: tuple[str, ...] = (
    "get me", "get", "bring me", "bring", "fetch me", "fetch", "find me", "find", "give me",
    "throw away",
)
"""Phrases that ask for something; stripped from the front of the description."""

POLITENESS: tuple[str, ...] = ("could you", "can you", "please")
"""Phrases that carry no meaning for the search; removed wherever they are."""

ARTICLES: tuple[str, ...] = ("a", "an", "the")

# The words of a description, by slot, in the order a description uses them:
# "[fresh] [ripe] [small] [bright] [red] [and green] [round] apple [with a greenish tinge]".
FRESHNESS = ("fresh", "ripe", "unripe", "rotten", "spoiled", "mouldy", "crisp", "healthy")
SIZES = ("small", "large", "big", "medium sized")
TONES = ("bright", "deep", "dark", "light", "pale", "dull", "vivid")
HUES = ("red", "green", "yellow", "orange", "brown", "black", "golden", "crimson", "maroon",
        "lime", "reddish", "greenish", "yellowish", "brownish")
SHAPES = ("round", "spherical", "curved", "long")
WITH_PHRASES = (
    "a greenish tinge", "a reddish tinge", "a yellowish tinge", "a brownish tinge",
    "smooth skin", "shiny skin", "glossy skin", "bumpy peel", "dimpled skin", "brown spots",
    "dark patches", "dark mouldy patches",
)
"""What may follow "with" after the object word."""

COLOUR_WORDS: tuple[str, ...] = tuple(w for w in (*TONES, *HUES, "sunny") if w != "orange")
"""Words that say a colour, for the imagination's colour code ("sunny yellow" is a training
caption's; "orange" is left out: in "an orange" and "an orange orange" alike it names the
fruit, so a plain orange's colour comes from its kind)."""

ATTRIBUTES: tuple[str, ...] = tuple(dict.fromkeys(
    w for group in (FRESHNESS, SIZES, TONES, HUES, SHAPES, WITH_PHRASES, ("and", "with"))
    for phrase in group for w in phrase.split()))
"""Every word a description may use besides the object word."""

ROOM_PREPOSITIONS: tuple[str, ...] = ("from", "in", "at", "inside", "of")

_WORD = re.compile(r"[a-z]+(?:-[a-z]+)*")


class CommandError(ValueError):
    """A command the robot cannot act on; the message says why and what it knows."""


@dataclass(frozen=True)
class Command:
    """What a person asked for.

    Attributes:
        room: Canonical room name.
        description: The object as described ("fresh ripe orange"), lower case.
        kind: The object word in it ("orange").
        action: ``fetch`` or ``throw away``.
        text: The text parsed.
    """

    room: str
    description: str
    kind: str
    action: str
    text: str


def words_of(text: str) -> list[str]:
    """Lower-case words, punctuation dropped ("Hall." -> "hall"; "medium-sized" kept)."""
    return _WORD.findall(text.lower())


def _find(words: list[str], phrase: list[str], start: int = 0) -> int:
    for i in range(start, len(words) - len(phrase) + 1):
        if words[i:i + len(phrase)] == phrase:
            return i
    return -1


def _remove_all(words: list[str], phrases: tuple[str, ...]) -> list[str]:
    for phrase in sorted(phrases, key=lambda p: -len(p.split())):
        split = phrase.split()
        while (i := _find(words, split)) >= 0:
            del words[i:i + len(split)]
    return words


def _strip_front(words: list[str], phrases: tuple[str, ...]) -> list[str]:
    ordered = sorted((p.split() for p in phrases), key=len, reverse=True)
    changed = True
    while changed and words:
        changed = False
        for split in ordered:
            if words[:len(split)] == split:
                del words[:len(split)]
                changed = True
                break
    return words


def _singular(word: str) -> str:
    for kind in OBJECTS:
        if word in (kind, kind + "s", kind + "es"):
            return kind
    return word


MAX_COMMAND_CHARS = 500
"""Longer commands are refused (DESIGN.md, "Precise meanings")."""


def rooms_named(words: list[str], rooms: Mapping[str, str]) -> set[str]:
    """Every canonical room that some room name or alias in ``words`` names."""
    return {canonical for alias, canonical in rooms.items() if _find(words, words_of(alias)) >= 0}


def find_room(words: list[str], rooms: Mapping[str, str]) -> tuple[str, int, int] | None:
    """The canonical room, and the word span it takes, of the longest room phrase in words."""
    best: tuple[str, int, int] | None = None
    for alias, canonical in rooms.items():
        split = words_of(alias)
        i = _find(words, split)
        if i >= 0 and (best is None or len(split) > best[2] - best[1]):
            best = (canonical, i, i + len(split))
    return best


def _object_at(words: list[str]) -> tuple[int, int] | None:
    """(index of the object word, index of the with-phrase or len(words)), or None.

    The noun is the last object word before a with-phrase ("an apple with orange skin" is an
    apple); the with-phrase belongs to the description ("... with a greenish tinge").
    """
    kinds = [i for i, w in enumerate(words) if w in OBJECTS]
    if not kinds:
        return None
    with_at = next((i for i in range(kinds[0], len(words)) if words[i] == "with"), len(words))
    return max(i for i in kinds if i < with_at), with_at


def object_of(description: str) -> str | None:
    """The object kind a description names ("an orange with a greenish tinge" -> "orange")."""
    words = [_singular(w) for w in words_of(description)]
    found = _object_at(words)
    return None if found is None else words[found[0]]


ROTTEN_WORDS: tuple[str, ...] = ("rotten", "spoiled", "mouldy", "spots", "patches")
"""Words that say a fruit is rotten (the freshness words and the rotten with-phrases,
"brown spots", "dark patches")."""


def parse_command(text: str, rooms: Mapping[str, str]) -> Command:
    """Split a command into its room and the description of the object.

    Args:
        text: What the person said, any case and punctuation.
        rooms: Every room name and alias (lower case) -> canonical name.

    Returns:
        The command.

    Raises:
        CommandError: An empty or over-long command, no room, an unknown room, two rooms,
            or no object word; the message lists what is known.
    """
    if len(text) > MAX_COMMAND_CHARS:
        raise CommandError(f"the command is {len(text)} characters long; say it in at most "
                           f"{MAX_COMMAND_CHARS}")
    words = words_of(text)
    known_rooms = ", ".join(sorted(set(rooms.values())))
    if not words:
        raise CommandError("the command is empty; say e.g. 'get me a red apple from the "
                           f"kitchen' (rooms: {known_rooms})")
    found = find_room(words, rooms)
    named = rooms_named(words, rooms)
    if len(named) > 1:
        raise CommandError(f"{text!r} names {len(named)} rooms ({', '.join(sorted(named))}); "
                           "say one room to search")
    if found is None:
        after = [words[i + 1:] for i, w in enumerate(words) if w in ROOM_PREPOSITIONS]
        tail = [w for w in (after[-1] if after else []) if w not in (*ARTICLES, "please")]
        if tail and _singular(tail[0]) not in OBJECTS:
            raise CommandError(f"unknown room {' '.join(tail)!r} in {text!r}; "
                               f"known rooms: {known_rooms}")
        raise CommandError(f"no room in {text!r}; say where, e.g. '... from the kitchen' "
                           f"(known rooms: {known_rooms})")
    room, start, end = found
    # The room clause: the room and the preposition and article just before it.
    while start > 0 and words[start - 1] in ARTICLES + ROOM_PREPOSITIONS:
        start -= 1
    rest = words[:start] + words[end:]
    action = "throw away" if _find(rest, ["throw", "away"]) >= 0 else "fetch"
    rest = _remove_all(rest, POLITENESS)
    rest = _strip_front(rest, REQUESTS + ARTICLES)
    rest = [_singular(w) for w in rest]
    found_object = _object_at(rest)
    if found_object is None:
        raise CommandError(f"no object in {text!r}; known objects: {', '.join(OBJECTS)}")
    last, with_at = found_object
    description = " ".join(rest[:last + 1] + rest[with_at:])
    return Command(room=room, description=description, kind=rest[last], action=action,
                   text=text)
