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
