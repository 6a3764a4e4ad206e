"""What a mission says on the terminal while it runs: one line per phase, a spinner meanwhile.

With rich: while a phase (understanding the command, going to the room, the search, the
approach; in a delivery, the pick, the carry and the hand-over) runs, a spinner names it on a
terminal; when it ends, one line says how it ended and how long it took, simulated and wall.
Loading the models is announced the same way. On a pipe or a file only the lines are written.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rich.console import Console
from rich.status import Status as Spinner

LABELS = {"Understand": "understand the command", "GoToRoom": "go to the room",
          "Imagine": "imagine (waiting)", "Search": "search",
          "Timeout AlignAndApproach": "approach", "ReachIt": "reach it",
          "Pick": "pick it up", "CarryTo": "carry it to the person", "HandOver": "hand it over",
          "Report": "report"}
MARKS = {"SUCCESS": "[green]✓[/]", "FAILURE": "[red]✕[/]"}


class PhaseLines:
    """Announces phases as they start and end.

    Args:
        console: Where to write (default: stdout).
    """

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(highlight=False, soft_wrap=True)
        self._spinner: Spinner | None = None

    @contextlib.contextmanager
    def loading(self, what: str) -> Iterator[None]:
        """A spinner while ``what`` loads, then one line."""
        with self.console.status(f"loading {what}…"):
            yield
        self.console.print(f"[green]✓[/] loaded {what}")

    def started(self, name: str) -> None:
        """A phase began: spin with its name."""
        self._stop()
        self._spinner = self.console.status(f"{LABELS.get(name, name)}…")
        self._spinner.start()

    def ended(self, name: str, status: str, sim_s: float, wall_s: float) -> None:
        """A phase ended: one line."""
        self._stop()
        self.console.print(f"{MARKS.get(status, '?')} {LABELS.get(name, name):<24} "
                           f"{sim_s:6.1f} s simulated  {wall_s:5.1f} s wall")

    def close(self) -> None:
        """Stop any spinner."""
        self._stop()

    def _stop(self) -> None:
        if self._spinner is not None:
            self._spinner.stop()
            self._spinner = None
