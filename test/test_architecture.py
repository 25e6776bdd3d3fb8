"""The package's layers: a core free of rclpy, the contract layer under fleet/, bag/, nodes/; no cycles."""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

PACKAGE = Path(__file__).parents[1] / "qmacn_ros"
ROS_ONLY = PACKAGE / "nodes"


@cache
def _tree(path: Path) -> ast.Module:
    """The parsed module at ``path``, parsed once per session (every test here walks the whole package)."""
    return ast.parse(path.read_text(), filename=str(path))


def _imports(path: Path) -> set[str]:
    tree = _tree(path)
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


# the core's layers, lowest first: a module may import its own layer and the ones before it; interface is
# the contract layer (profile, topic table, status records, parameter packets) every process shares
LAYERS = ("schema", "seeding", "env", "quantum", "learning", "interface", "experiments")
ABOVE_THE_CORE = ("bag", "fleet", "nodes", "tools")  # bag and fleet use the core; nodes and tools use them


def _qmacn_imports(path: Path) -> set[str]:
    """The first package level below qmacn_ros of every qmacn_ros import (also inside functions)."""
    tree = _tree(path)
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
            if layer in LAYERS and target in ABOVE_THE_CORE:
                offenders.append(f"{path.relative_to(PACKAGE)} -> {target}")
            if (layer in ("bag", "fleet") and target == "nodes") or (layer != "tools" and target == "tools"):
                offenders.append(f"{path.relative_to(PACKAGE)} -> {target}")
    assert offenders == []


def test_fleet_holds_no_command_line_or_root_only_code():
    """Operations tools (argument parsing, mains, network namespaces as root) live in qmacn_ros/tools/."""
    offenders = []
    for path in (PACKAGE / "fleet").rglob("*.py"):
        tree = _tree(path)
        for node in ast.walk(tree):
            if (isinstance(node, ast.FunctionDef) and node.name == "main") or (
                    isinstance(node, ast.Attribute) and node.attr == "geteuid") or (
                    isinstance(node, ast.Compare) and isinstance(node.left, ast.Name)
                    and node.left.id == "__name__"):
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
        if "argparse" in _imports(path):
            offenders.append(f"{path.relative_to(PACKAGE)}: imports argparse")
    assert offenders == []


def test_contract_layer_depends_only_on_the_core_below_it():
    allowed = set(LAYERS[:LAYERS.index("interface") + 1])
    offenders = [f"{path.relative_to(PACKAGE)} -> {target}" for path in (PACKAGE / "interface").rglob("*.py")
                 for target in _qmacn_imports(path) - allowed]
    assert offenders == []


def test_bag_reads_only_the_contract_layer_and_the_core():
    allowed = {"bag", *LAYERS}
    offenders = [f"{path.relative_to(PACKAGE)} -> {target}"
                 for path in (PACKAGE / "bag").rglob("*.py") for target in _qmacn_imports(path) - allowed]
    assert offenders == []


def _module_of(name: str) -> str | None:
    """The package module ``name`` names (a module, a package's __init__, or None outside the package)."""
    parts = name.split(".")
    while parts:
        path = PACKAGE.parent.joinpath(*parts)
        if path.with_suffix(".py").is_file() or (path / "__init__.py").is_file():
            return ".".join(parts)
        parts.pop()
    return None


def _module_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in it, also under ``if TYPE_CHECKING``)."""
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        targets: set[str] = set()
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            targets.update(t for t in map(_module_of, names) if t is not None and t != module)
        graph[module] = targets
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles():
    assert [sorted(c) for c in _cycles(_module_graph())] == []


def test_cycle_finder_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]
    assert _module_of("qmacn_ros.interface.topics.Topic") == "qmacn_ros.interface.topics"


def test_layer_scanner_sees_an_upward_import(tmp_path):
    sample = tmp_path / "m.py"
    sample.write_text("def f():\n    from qmacn_ros.learning.checkpoint import load_checkpoint\n")
    assert _qmacn_imports(sample) == {"learning"}
    assert LAYERS.index("learning") > LAYERS.index("quantum")
