"""navigation/ and perception/ are pure: no py_trees, no pybullet (navigation: no torch)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "navigation": {"py_trees", "pybullet", "pybullet_utils", "torch", "sim_world", "behaviours",
                   "executive"},
    "perception": {"py_trees", "pybullet", "pybullet_utils", "sim_world", "behaviours",
                   "executive"},
    "behaviours": {"pybullet", "pybullet_utils", "executive"},
    "sim_world": {"py_trees", "behaviours", "executive"},
}


def _imports(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module.split(".")[0]


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_point_one_way(package):
    files = list((ROOT / package).rglob("*.py"))
    assert files, f"{package}/ has no modules"
    bad = {(f.relative_to(ROOT).as_posix(), m) for f in files for m in _imports(f)
           if m in FORBIDDEN[package]}
    assert not bad, f"forbidden imports: {sorted(bad)}"


def test_the_robot_interface_and_the_behaviours_load_no_simulator():
    import subprocess
    import sys

    code = ("import sys, sim_world, sim_world.interface, sim_world.house, behaviours.sensors, "
            "behaviours.approach; print('pybullet' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"
