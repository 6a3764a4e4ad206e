"""The code stays readable: small functions, behaviours of a few dozen lines, a short tree."""

import ast
from pathlib import Path

import py_trees

from executive.tree import create_root
from sim_world.house import DEFAULT_HOUSE

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("executive", "behaviours", "perception", "navigation", "sim_world")


def _definitions():
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                    yield path.relative_to(ROOT).as_posix(), node


def test_no_function_is_over_60_lines():
    long = [(f, n.name, n.end_lineno - n.lineno + 1) for f, n in _definitions()
            if not isinstance(n, ast.ClassDef) and n.end_lineno - n.lineno + 1 > 60]
    assert not long


def test_no_behaviour_class_is_over_200_lines():
    long = [(f, n.name, n.end_lineno - n.lineno + 1) for f, n in _definitions()
            if isinstance(n, ast.ClassDef) and f.startswith("behaviours/")
            and n.end_lineno - n.lineno + 1 > 200]
    assert not long


def test_the_fetch_tree_prints_in_120_lines_or_fewer():
    printed = py_trees.display.ascii_tree(create_root(DEFAULT_HOUSE))
    assert len(printed.strip().splitlines()) <= 120
