"""The core stays free of rclpy: only qmacn_ros/nodes may import it."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).parents[1] / "qmacn_ros"
ROS_ONLY = PACKAGE / "nodes"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_core_modules_do_not_import_rclpy():
    core = [p for p in PACKAGE.rglob("*.py") if ROS_ONLY not in p.parents]
    assert core, "no core modules found"
    offenders = [str(p.relative_to(PACKAGE)) for p in core if {"rclpy", "qmacn_msgs"} & _imports(p)]
    assert offenders == []


def test_import_scanner_sees_rclpy(tmp_path):
    sample = tmp_path / "m.py"
    sample.write_text("from rclpy.node import Node\nimport numpy\n")
    assert {"rclpy", "numpy"} <= _imports(sample)


# the core's layers, lowest first: a module may import its own layer and the ones before it
LAYERS = ("schema", "seeding", "env", "quantum", "learning", "experiments")


def _qmacn_imports(path: Path) -> set[str]:
    """The first package level below qmacn_ros of every qmacn_ros import (also inside functions)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        modules = []
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            modules = [node.module]
        names.update(m.split(".")[1] for m in modules if m.startswith("qmacn_ros."))
    return names


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def test_core_imports_only_downward():
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        layer = _layer(path)
        for target in _qmacn_imports(path) - {layer}:
            if layer in LAYERS and target in LAYERS and LAYERS.index(target) > LAYERS.index(layer):
                offenders.append(f"{path.relative_to(PACKAGE)} -> {target}")
            if layer in LAYERS and target in ("bag", "fleet", "nodes"):
                offenders.append(f"{path.relative_to(PACKAGE)} -> {target}")
            if layer in ("bag", "fleet") and target == "nodes":
                offenders.append(f"{path.relative_to(PACKAGE)} -> {target}")
    assert offenders == []


def test_layer_scanner_sees_an_upward_import(tmp_path):
    sample = tmp_path / "m.py"
    sample.write_text("def f():\n    from qmacn_ros.learning.checkpoint import load_checkpoint\n")
    assert _qmacn_imports(sample) == {"learning"}
    assert LAYERS.index("learning") > LAYERS.index("quantum")
