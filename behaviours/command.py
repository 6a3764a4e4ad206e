"""Understanding the command: transcribe (if spoken), parse, imagine.

Each behaviour does its work in one tick (transcription and imagination take well under a
second on this machine, so polling a worker would only add machinery) and records a failed
outcome with the reason when the command cannot be acted on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.outcome import Outcome, record
from perception.closed_set import ClosedSet
from perception.command import CommandError, parse_command
from perception.matcher import Imagined
from perception.speech import AudioError


class Transcribe(py_trees.behaviour.Behaviour):
    """Speech to text when the command is audio; passes straight through when it is text.

    Blackboard variables:
        /mission/utterance [r]: Path of the WAV, or None.
        /services/transcriber [r]: perception.speech.Transcriber (only read for audio).
        /mission/text [w]: the text.
        /outcome [w]: failed, if the audio is unusable.
    """

    def __init__(self, name: str = "Transcribe") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.UTTERANCE, access=Access.READ)
        self.bb.register_key(keys.TRANSCRIBER, access=Access.READ)
        self.bb.register_key(keys.TEXT, access=Access.WRITE)
        self.bb.register_key(keys.OUTCOME, access=Access.WRITE)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with the text; FAILURE if the audio cannot be heard."""
        utterance = self.bb.get(keys.UTTERANCE)
        if utterance is None:
            self.feedback_message = "text command, nothing to transcribe"
            return Status.SUCCESS
        try:
            text = self.bb.get(keys.TRANSCRIBER).transcribe(Path(utterance))
        except AudioError as e:
            record(self.bb, Outcome.failed(f"speech: {e}"))
            self.feedback_message = str(e)
            return Status.FAILURE
        self.bb.set(keys.TEXT, text)
        self.feedback_message = f"heard {text!r}"
        return Status.SUCCESS


class ParseCommand(py_trees.behaviour.Behaviour):
    """Splits the text into the room and the object's description.

    Args:
        rooms: Every room name and alias (lower case) -> canonical name.

    Blackboard variables:
        /mission/text [r]
        /mission/room [w], /mission/description [w], /mission/kind [w]
        /outcome [w]: failed, naming the known rooms or objects, if the text does not parse.
    """

    def __init__(self, rooms: dict[str, str], name: str = "ParseCommand") -> None:
        super().__init__(name)
        self.rooms = dict(rooms)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.TEXT, access=Access.READ)
        for key in (keys.ROOM, keys.DESCRIPTION, keys.KIND, keys.OUTCOME):
            self.bb.register_key(key, access=Access.WRITE)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS with room and description; FAILURE otherwise."""
        try:
            command = parse_command(self.bb.get(keys.TEXT), self.rooms)
        except CommandError as e:
            record(self.bb, Outcome.failed(f"command: {e}"))
            self.feedback_message = str(e)
            return Status.FAILURE
        self.bb.set(keys.ROOM, command.room)
        self.bb.set(keys.DESCRIPTION, command.description)
        self.bb.set(keys.KIND, command.kind)
        self.feedback_message = f"{command.description!r} in the {command.room}"
        return Status.SUCCESS


class Imagine(py_trees.behaviour.Behaviour):
    """Imagines the described object; writes the pictures, their colours and the search reference.

    Args:
        count: Pictures to imagine.
        pool: Pictures drawn, of which the ``count`` the description's colour words, then
            the imaginer's critic, fit best are kept
            (perception.imagination.keep_said_colours); None: ``count``. The pictures are
            the generator's own, never recoloured.

    Blackboard variables:
        /mission/description [r]
        /services/imagine [r]: perception.imagination.Imaginer.
        /services/similarity [r]: perception.similarity.DeepSimilarity.
        /imagination/images [w], /imagination/colours [w], /imagination/reference [w]
    """

    def __init__(self, count: int = 4, pool: int | None = None, name: str = "Imagine") -> None:
        super().__init__(name)
        self.count = count
        self.pool = pool
        self.rng = np.random.default_rng(0)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.DESCRIPTION, keys.IMAGINE, keys.SIMILARITY):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.IMAGES, keys.COLOURS, keys.REFERENCE):
            self.bb.register_key(key, access=Access.WRITE)

    def setup(self, **kwargs: Any) -> None:
        """Take a stream of its own from the mission's random generator (``rng=``), if given.

        Its own, so that how many pictures it draws (``pool``) does not move the draws of
        the behaviours after it (Algorithm 1's goals).
        """
        if "rng" in kwargs:
            self.rng = kwargs["rng"].spawn(1)[0]

    def update(self) -> Status:
        """SUCCESS with the pictures."""
        images = self.bb.get(keys.IMAGINE).imagine(self.bb.get(keys.DESCRIPTION), self.count,
                                                   self.rng, pool=self.pool)
        reference = Imagined.from_images(images, self.bb.get(keys.SIMILARITY))
        self.bb.set(keys.IMAGES, images)
        self.bb.set(keys.COLOURS, reference.colours)
        self.bb.set(keys.REFERENCE, reference)
        top = reference.colours[0]
        self.feedback_message = (f"{len(images)} pictures, main colour RGB "
                                 f"{tuple(round(c) for c in top.rgb)}")
        return Status.SUCCESS


class ClosedSetClass(py_trees.behaviour.Behaviour):
    """The baseline's stand-in for Imagine: search for the command's object class.

    Nothing is imagined; the reference is the closed-set classifier's class of the command's
    object word (perception.closed_set). Fails with an outcome when the classifier does not
    know that kind.

    Blackboard variables:
        /mission/kind [r]
        /services/classifier [r]: perception.fruit_classifier.FruitClassifier.
        /imagination/images [w]: empty, /imagination/reference [w]
    """

    def __init__(self, name: str = "ClosedSetClass") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.KIND, keys.CLASSIFIER):
            self.bb.register_key(key, access=Access.READ)
        for key in (keys.IMAGES, keys.REFERENCE, keys.OUTCOME):
            self.bb.register_key(key, access=Access.WRITE)

    def update(self) -> Status:
        """SUCCESS with the class as the reference; FAILURE if the kind is unknown."""
        kind = self.bb.get(keys.KIND)
        try:
            reference = ClosedSet(self.bb.get(keys.CLASSIFIER), kind)
        except ValueError as e:
            record(self.bb, Outcome("failed", str(e)))
            self.feedback_message = str(e)
            return Status.FAILURE
        self.bb.set(keys.IMAGES, [])
        self.bb.set(keys.REFERENCE, reference)
        names = [reference.classifier.classes[i] for i in reference.columns()]
        self.feedback_message = f"closed set: {kind} = {', '.join(names)}"
        return Status.SUCCESS
