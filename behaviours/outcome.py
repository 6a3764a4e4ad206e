"""How a mission ended: ``fetched``, ``delivered``, ``not_found``, ``out_of_reach``, ``failed``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from behaviours import keys

OUTCOMES = ("fetched", "delivered", "not_found", "out_of_reach", "failed")


@dataclass(frozen=True)
class Outcome:
    """How the mission ended.

    Attributes:
        kind: ``fetched``, ``delivered`` (picked up and handed over), ``not_found``,
            ``out_of_reach`` (seen, and no side it can be reached from) or ``failed``.
        reason: Why, in one line.
    """

    kind: str
    reason: str

    def __post_init__(self) -> None:
        if self.kind not in OUTCOMES:
            raise ValueError(f"outcome {self.kind!r}: allowed {', '.join(OUTCOMES)}")

    @staticmethod
    def failed(reason: str) -> Outcome:
        """A failure with its reason."""
        return Outcome("failed", reason)


def record(bb: Any, outcome: Outcome) -> None:
    """Write the outcome unless one was recorded already (the first cause wins)."""
    if bb.get(keys.OUTCOME) is None:
        bb.set(keys.OUTCOME, outcome)
