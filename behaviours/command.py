"""Understanding the command: transcribe (if spoken), parse, imagine.

Transcribing and parsing take one tick each and record a failed outcome with the reason when
the command cannot be acted on. Imagining is started in a background thread
(:class:`StartImagine`) as soon as the command is parsed, so that the robot drives to the
room while the models load and the pictures are drawn, and is collected (:class:`Imagine`)
when the search needs the pictures; that tick waits for the thread, so that a run's ticks
never depend on how long the drawing took.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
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


def resolved(value: Any) -> Any:
    """A service from the blackboard, waiting for it where it is still loading (a Future)."""
    return value.result() if isinstance(value, Future) else value


class StartImagine(py_trees.behaviour.Behaviour):
    """Starts imagining the described object in the background; SUCCESS at once.

    Args:
        count: Pictures to imagine.
        pool: Pictures drawn, of which the ``count`` the description's colour words, then
            the imaginer's critic, fit best are kept
            (perception.imagination.keep_said_colours); None: ``count``. The pictures are
            the generator's own, never recoloured.

    Blackboard variables:
        /mission/description [r]
        /services/imagine [r]: perception.imagination.Imaginer, or its Future.
        /services/similarity [r]: perception.similarity.DeepSimilarity, or its Future.
        /imagination/job [w]: the Future of (pictures, reference).
    """

    def __init__(self, count: int = 4, pool: int | None = None,
                 name: str = "StartImagine") -> None:
        super().__init__(name)
        self.count = count
        self.pool = pool
        self.rng = np.random.default_rng(0)
        self.bb = self.attach_blackboard_client(name=name)
        for key in (keys.DESCRIPTION, keys.IMAGINE, keys.SIMILARITY):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.IMAGINATION_JOB, access=Access.WRITE)
        self.worker: ThreadPoolExecutor | None = None  # draws while the tree ticks on

    def setup(self, **kwargs: Any) -> None:
        """Take a stream of its own from the mission's random generator (``rng=``), if given.

        Its own, so that how many pictures it draws (``pool``) does not move the draws of
        the behaviours after it (Algorithm 1's goals).
        """
        if "rng" in kwargs:
            self.rng = kwargs["rng"].spawn(1)[0]

    def shutdown(self) -> None:
        """Let go of the worker; a drawing no one collected is dropped (the tree ended first)."""
        if self.worker is not None:
            self.worker.shutdown(wait=False, cancel_futures=True)
            self.worker = None

    def update(self) -> Status:
        """SUCCESS with the drawing started."""
        if self.worker is None:
            self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix=self.name)
        self.bb.set(keys.IMAGINATION_JOB, self.worker.submit(
            self._imagine, self.bb.get(keys.DESCRIPTION), self.bb.get(keys.IMAGINE),
            self.bb.get(keys.SIMILARITY)))
        self.feedback_message = "imagining in the background"
        return Status.SUCCESS

    def _imagine(self, description: str, imaginer: Any, similarity: Any
                 ) -> tuple[list[Any], Imagined]:
        images = resolved(imaginer).imagine(description, self.count, self.rng, pool=self.pool)
        return images, Imagined.from_images(images, resolved(similarity))


class Imagine(py_trees.behaviour.Behaviour):
    """Collects the pictures StartImagine is drawing; writes them, their colours, the reference.

    Blackboard variables:
        /imagination/job [r]
        /imagination/images [w], /imagination/colours [w], /imagination/reference [w]
    """

    def __init__(self, name: str = "Imagine") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.IMAGINATION_JOB, access=Access.READ)
        for key in (keys.IMAGES, keys.COLOURS, keys.REFERENCE):
            self.bb.register_key(key, access=Access.WRITE)

    def update(self) -> Status:
        """SUCCESS with the pictures (this tick waits for them if they are not drawn yet)."""
        images, reference = self.bb.get(keys.IMAGINATION_JOB).result()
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
        /services/classifier [r]: perception.fruit_classifier.FruitClassifier, or its
        Future (this tick waits for it).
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
            reference = ClosedSet(resolved(self.bb.get(keys.CLASSIFIER)), kind)
        except ValueError as e:
            record(self.bb, Outcome("failed", str(e)))
            self.feedback_message = str(e)
            return Status.FAILURE
        self.bb.set(keys.IMAGES, [])
        self.bb.set(keys.REFERENCE, reference)
        names = [reference.classifier.classes[i] for i in reference.columns()]
        self.feedback_message = f"closed set: {kind} = {', '.join(names)}"
        return Status.SUCCESS
