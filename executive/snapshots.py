"""Tree snapshots for the terminal: the whole tree, or only the path that ran, with a key.

ASCII snapshots are py_trees' own (``py_trees.display.ascii_tree``). The unicode form draws
the same nodes with py_trees' unicode symbols on box-drawing branches, so that it reads as
the tree it is. A snapshot of the path that ran shows the nodes that ran at all (their status
is not INVALID) and collapses the branches that never did.
"""

from __future__ import annotations

import uuid
from typing import Any

import py_trees
from py_trees.common import Status


def symbol_key(unicode: bool) -> str:
    """One line saying what the snapshot's symbols mean."""
    s = py_trees.display.unicode_symbols if unicode else py_trees.display.ascii_symbols
    return (f"key: {s['sequence_with_memory']} sequence  {s['sequence_without_memory']} "
            f"sequence without memory  {s['selector_with_memory']} selector  "
            f"{s['parallel']} parallel  {s['decorator']} decorator  {s['behaviour']} "
            f"behaviour  |  {s[Status.SUCCESS]} success  {s[Status.FAILURE]} failure  "
            f"{s[Status.RUNNING]} running  {s[Status.INVALID]} not run")


def _symbol(node: py_trees.behaviour.Behaviour, symbols: dict[Any, str]) -> str:
    if isinstance(node, py_trees.composites.Sequence):
        return str(symbols["sequence_with_memory" if node.memory else "sequence_without_memory"])
    if isinstance(node, py_trees.composites.Selector):
        return str(symbols["selector_with_memory" if node.memory else "selector_without_memory"])
    if isinstance(node, py_trees.composites.Parallel):
        return str(symbols["parallel"])
    if isinstance(node, py_trees.decorators.Decorator):
        return str(symbols["decorator"])
    return str(symbols["behaviour"])


def unicode_tree(root: py_trees.behaviour.Behaviour, show_status: bool = False,
                 only_ran: bool = False) -> str:
    """The tree with py_trees' unicode symbols on box-drawing branches.

    Args:
        root: The tree.
        show_status: Each node's status symbol and feedback message.
        only_ran: Leave out the children of nodes that never ran.
    """
    symbols = py_trees.display.unicode_symbols
    lines: list[str] = []

    def walk(node: py_trees.behaviour.Behaviour, prefix: str, last: bool, top: bool) -> None:
        branch = "" if top else ("└── " if last else "├── ")
        text = f"{prefix}{branch}{_symbol(node, symbols)} {node.name}"
        if show_status and node.status != Status.INVALID:
            text += f" [{symbols[node.status]}]"
            if node.feedback_message:
                text += f" -- {node.feedback_message}"
        lines.append(text)
        children = node.children
        if only_ran and node.status == Status.INVALID:
            children = []
        inner = prefix if top else prefix + ("    " if last else "│   ")
        for k, child in enumerate(children):
            walk(child, inner, k == len(children) - 1, False)

    walk(root, "", True, True)
    return "\n".join(lines)


def ran_snapshot(root: py_trees.behaviour.Behaviour, unicode: bool) -> str:
    """The path that ran: every node that ran at all, with statuses and messages, and a key."""
    if unicode:
        tree = unicode_tree(root, show_status=True, only_ran=True)
    else:
        ran: dict[uuid.UUID, Status] = {node.id: node.status for node in root.iterate()
                                        if node.status != Status.INVALID}
        tree = py_trees.display.ascii_tree(root, show_only_visited=True, show_status=True,
                                           visited=ran)
    return f"{tree.rstrip()}\n{symbol_key(unicode)}"
