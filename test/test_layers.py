"""The layers of docs/DESIGN.md hold, function-local imports included: core imports nothing of bag, nodes,
cli, mcap or rclpy; bag imports no nodes, cli or rclpy; nodes import no cli (the commands, which may import
everything)."""
import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "mtaps_ros"
FORBIDDEN = {
    "core": ("mtaps_ros.bag", "mtaps_ros.nodes", "mtaps_ros.cli", "mcap", "mcap_ros2", "rclpy", "mtaps_interfaces",
             "std_msgs"),
    "bag": ("mtaps_ros.nodes", "mtaps_ros.cli", "rclpy", "mtaps_interfaces", "std_msgs"),
    "nodes": ("mtaps_ros.cli",),
}


def imported_modules(path, root):
    """Every module a file imports, at any depth (relative imports resolved against its package)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                yield f"{base}.{node.module}" if node.module else base
            else:
                yield node.module


def violations(layer, package=PACKAGE):
    found = []
    for path in sorted((package / layer).rglob("*.py")):
        for module in imported_modules(path, package.parent):
            if any(module == bad or module.startswith(bad + ".") for bad in FORBIDDEN[layer]):
                found.append(f"{path.relative_to(package.parent)} imports {module}")
    return found


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layer_imports_nothing_above_it(layer):
    assert violations(layer) == []


def test_the_check_sees_function_local_and_relative_imports(tmp_path):
    """The check itself can fail: in a package laid out like ours, a function-local rclpy import and a
    relative import of bag from core are both found, and a core-to-core import is not."""
    core = tmp_path / "mtaps_ros" / "core"
    core.mkdir(parents=True)
    (core / "probe.py").write_text("from . import learner\n\ndef f():\n    import rclpy\n"
                                   "    from ..bag import reader\n")
    assert violations("core", tmp_path / "mtaps_ros") == ["mtaps_ros/core/probe.py imports rclpy",
                                                          "mtaps_ros/core/probe.py imports mtaps_ros.bag"]
