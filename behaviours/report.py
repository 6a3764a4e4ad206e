"""Ending the mission: outcome leaves, the report, and a simulated-time timeout.

- ``Declare(outcome)`` records an outcome and returns a set status (e.g. ``not_found`` after
  the whole search failed, then FAILURE so the mission stops there);
- ``Conclude`` closes a mission that failed without saying why;
- ``Report`` writes a one-line feedback of the outcome (the runner writes the files);
- ``SimTimeout`` fails its child after a duration of *simulated* time (py_trees' Timeout
  uses the wall clock, which would make runs depend on the machine's speed);
- ``SensorGuard`` ends its child as ``failed``, reason ``sensor fault: ...``, once a sensor
  fault (behaviours.sensors.SensorHealth) has lasted its limit.
"""

from __future__ import annotations

import py_trees
from py_trees.common import Access, Status

from behaviours import keys
from behaviours.outcome import Outcome, record


class Declare(py_trees.behaviour.Behaviour):
    """Records an outcome (unless one exists) and returns ``status``.

    Blackboard variables:
        /outcome [w]
    """

    def __init__(self, outcome: Outcome, status: Status, name: str | None = None) -> None:
        super().__init__(name or f"Declare {outcome.kind}")
        self.outcome = outcome
        self.status_to_return = status
        self.bb = self.attach_blackboard_client(name=self.name)
        self.bb.register_key(keys.OUTCOME, access=Access.WRITE)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """The configured status."""
        record(self.bb, self.outcome)
        self.feedback_message = f"{self.outcome.kind}: {self.outcome.reason}"
        return self.status_to_return


class Conclude(py_trees.behaviour.Behaviour):
    """After a failed mission: records ``failed`` with the failing step if nothing else did.

    Args:
        steps: The mission's steps, to name the one that failed.
        prefix: Put before the failing step in the reason (a subtree's own ``Conclude``).
        status: What it returns once it has recorded (a subtree's: FAILURE, so the steps
            above it fail too).

    Blackboard variables:
        /outcome [w]
    """

    def __init__(self, steps: py_trees.behaviour.Behaviour, name: str = "Conclude",
                 prefix: str = "", status: Status = Status.SUCCESS) -> None:
        super().__init__(name)
        self.steps, self.prefix, self.end = steps, prefix, status
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.OUTCOME, access=Access.WRITE)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """SUCCESS (the mission is over either way), or ``status``."""
        # The deepest failures on a chain of failures from the steps down: a failed node none
        # of whose children failed (a leaf, or a timeout that cancelled its running child),
        # not one under a node that turned its failure into success (a loop's normal end).
        failed = [b for b in self.steps.iterate() if b.status == Status.FAILURE
                  and not any(c.status == Status.FAILURE for c in b.children)
                  and self._failed_up_to_steps(b)]
        limit = self.steps.parent  # the mission's time limit, which stops the steps it ends
        if not failed and limit is not None and limit.status == Status.FAILURE:
            failed = [limit]
        where = f"{failed[0].name}: {failed[0].feedback_message}" if failed else "unknown step"
        record(self.bb, Outcome.failed(self.prefix + where))
        self.feedback_message = str(self.bb.get(keys.OUTCOME).kind)
        return self.end

    def _failed_up_to_steps(self, node: py_trees.behaviour.Behaviour) -> bool:
        while node is not self.steps and node.parent is not None:
            node = node.parent
            if node.status != Status.FAILURE:
                return False
        return True


class Report(py_trees.behaviour.Behaviour):
    """Says the outcome; SUCCESS ends the mission.

    Blackboard variables:
        /outcome [r]
    """

    def __init__(self, name: str = "Report") -> None:
        super().__init__(name)
        self.bb = self.attach_blackboard_client(name=name)
        self.bb.register_key(keys.OUTCOME, access=Access.READ)

    def update(self) -> Status:
        """SUCCESS."""
        outcome = self.bb.get(keys.OUTCOME)
        self.feedback_message = f"{outcome.kind}: {outcome.reason}" if outcome else "no outcome"
        return Status.SUCCESS


class SimTimeout(py_trees.decorators.Decorator):
    """FAILURE once the child has been running for ``duration_s`` of simulated time.

    Blackboard variables:
        /sensors/time_s [r]
    """

    def __init__(self, child: py_trees.behaviour.Behaviour, duration_s: float,
                 name: str | None = None) -> None:
        super().__init__(name=name or f"Timeout {duration_s:g}s", child=child)
        self.duration_s = duration_s
        self.start_s = 0.0
        self.bb = self.attach_blackboard_client(name=self.name)
        self.bb.register_key(keys.TIME_S, access=Access.READ)

    def initialise(self) -> None:
        """Start the clock."""
        self.start_s = float(self.bb.get(keys.TIME_S))

    def update(self) -> Status:
        """The child's status, or FAILURE when time is up."""
        elapsed = float(self.bb.get(keys.TIME_S)) - self.start_s
        if self.decorated.status == Status.RUNNING and elapsed >= self.duration_s:
            self.feedback_message = f"timed out after {elapsed:.1f} s"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        self.feedback_message = f"{elapsed:.1f} of {self.duration_s:g} s"
        return self.decorated.status


class SensorGuard(py_trees.decorators.Decorator):
    """FAILURE, the outcome ``failed: sensor fault: ...``, once a fault has lasted ``limit_s``.

    Blackboard variables:
        /sensors/fault [r], /sensors/fault_since_s [r], /sensors/time_s [r]
        /outcome [w]
    """

    def __init__(self, child: py_trees.behaviour.Behaviour, limit_s: float,
                 name: str = "SensorGuard") -> None:
        super().__init__(name=name, child=child)
        self.limit_s = limit_s
        self.bb = self.attach_blackboard_client(name=self.name)
        for key in (keys.FAULT, keys.FAULT_SINCE_S, keys.TIME_S):
            self.bb.register_key(key, access=Access.READ)
        self.bb.register_key(keys.OUTCOME, access=Access.WRITE)
        self.bb.set(keys.OUTCOME, None, overwrite=False)

    def update(self) -> Status:
        """The child's status, or FAILURE once a fault has lasted the limit."""
        fault = self.bb.get(keys.FAULT) if self.bb.exists(keys.FAULT) else None
        if fault is None or self.decorated.status != Status.RUNNING:
            self.feedback_message = fault or "no sensor fault"
            return self.decorated.status
        lasted = float(self.bb.get(keys.TIME_S)) - float(self.bb.get(keys.FAULT_SINCE_S))
        if lasted < self.limit_s:
            self.feedback_message = f"{fault}, for {lasted:.0f} of {self.limit_s:g} s"
            return self.decorated.status
        record(self.bb, Outcome.failed(f"sensor fault: {fault}, for {lasted:.0f} s"))
        self.decorated.stop(Status.INVALID)
        self.feedback_message = f"sensor fault: {fault}"
        return Status.FAILURE
