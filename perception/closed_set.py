"""The closed-set detector: the evaluation's baseline (the paper's YOLOv4 role).

It searches with the same proposals and the same size check as the robot that imagines, but
scores each box by a CNN classifier trained on the fixed training classes alone
(perception.fruit_classifier): the command's object word picks the classes of that kind
("orange": fresh orange and rotten orange), a box's score is their summed probability, and
the best box over the threshold wins. It never sees the description's other words, which is
the point: asked for "an orange with a greenish tinge", it goes to whatever looks most like
an orange.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from perception.colours import Colour
from perception.matcher import Scores

if TYPE_CHECKING:
    from perception.fruit_classifier import FruitClassifier

CLOSED_SET_THRESHOLD = 0.5
"""A box is the object when the classifier gives its kind more than even odds."""


@dataclass(frozen=True)
class ClosedSet:
    """Boxes scored by the classifier's probability of one object kind.

    Attributes:
        classifier: The trained fruit classifier.
        kind: The command's object word (apple, orange, banana).
        threshold: Smallest probability of a match.
    """

    classifier: FruitClassifier = field(repr=False, compare=False)
    kind: str
    threshold: float = CLOSED_SET_THRESHOLD

    def __post_init__(self) -> None:
        if not self.columns():
            known = sorted({c.split()[-1] for c in self.classifier.classes})
            raise ValueError(f"the closed-set classifier knows no {self.kind!r}; "
                             f"it knows {', '.join(known)}")

    def columns(self) -> list[int]:
        """The classifier's classes of this kind."""
        return [i for i, c in enumerate(self.classifier.classes)
                if c.split()[-1] == self.kind]

    @property
    def colours(self) -> Sequence[Colour] | None:
        """No colour filter: the baseline has no imagined colours."""
        return None

    def score(self, crops: Sequence[NDArray[np.uint8]]) -> list[Scores]:
        """Each crop's probability of the kind."""
        if not crops:
            return []
        p = self.classifier.probabilities(list(crops))[:, self.columns()].sum(axis=1)
        return [Scores(float(v), float(v)) for v in p]
