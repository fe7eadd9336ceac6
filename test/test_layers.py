"""The layers' import rules (docs/architecture.md), read from the source with an AST walk.

Every ``import`` and ``from ... import`` anywhere in a module counts, at top level or inside a
function, so a lazy import cannot slip past.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "irf_gait_ros"
FOREIGN_TO_CORE = {"rclpy", "pybullet", "pybullet_data", "pybullet_utils", "mujoco", "matplotlib"}
ROS = {"rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "geometry_msgs", "sensor_msgs",
       "nav_msgs", "visualization_msgs", "rosgraph_msgs", "irf_gait_msgs", "diagnostic_msgs"}  # fmt: skip

# layer -> (project layers it may import, third-party top-level modules it must not import)
RULES: dict[str, tuple[set[str], set[str]]] = {
    "planning": ({"config", "errors", "compiled", "planning"}, FOREIGN_TO_CORE | ROS | {"pinocchio"}),
    "robot": ({"config", "errors", "compiled", "robot"}, FOREIGN_TO_CORE | ROS),
    "control": ({"config", "errors", "compiled", "planning", "robot", "control"}, FOREIGN_TO_CORE | ROS),
    "estimation": ({"config", "errors", "compiled", "robot", "estimation"}, FOREIGN_TO_CORE | ROS),
    "ros": (
        {"config", "errors", "compiled", "planning", "robot", "control", "estimation", "ros"},
        {"pybullet", "mujoco"},
    ),
    "config": ({"errors"}, FOREIGN_TO_CORE | ROS),
    "errors": (set(), FOREIGN_TO_CORE | ROS),
    # numba's njit for the hot path's arithmetic (compiled.py): the core's own base, like errors.
    "compiled": (set(), FOREIGN_TO_CORE | ROS | {"pinocchio", "proxsuite"}),
    # The hardware stand-in: the robot's description and the messages, nothing of the controller
    # (compiled: the F/T arithmetic's kernels, sensors.py).
    "sim_bridge": ({"config", "errors", "compiled", "robot", "ros", "sim_bridge"}, set()),
}


def _layer(path: Path) -> str:
    rel = path.relative_to(ROOT).parts
    if rel[0] == "sim_bridge":
        return "sim_bridge"
    return rel[1].removesuffix(".py")


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def _modules() -> list[Path]:
    files = sorted((ROOT / PACKAGE).rglob("*.py")) + sorted((ROOT / "sim_bridge").rglob("*.py"))
    return [f for f in files if f.name != "__init__.py" or f.parent.name in ("sim_bridge",)]


def _target(name: str) -> str:
    """The layer (or 'sim_bridge', or a third-party top-level module) an import names."""
    parts = name.split(".")
    if parts[0] == PACKAGE:
        return parts[1] if len(parts) > 1 else PACKAGE
    return parts[0]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_module_imports_only_what_its_layer_may(path: Path) -> None:
    layer = _layer(path)
    if layer == "tools":
        return  # the tools (CLI, plots, benchmarks, demo) may use every layer and the simulator
    allowed, forbidden = RULES[layer]
    for name in _imports(path):
        target = _target(name)
        if name.split(".")[0] == PACKAGE:
            assert target in allowed, f"{path.relative_to(ROOT)} ({layer}) imports {name}"
        elif target == "sim_bridge":
            assert layer == "sim_bridge", f"{path.relative_to(ROOT)} ({layer}) imports the simulator"
        else:
            assert target not in forbidden, f"{path.relative_to(ROOT)} ({layer}) imports {name}"


def test_every_module_belongs_to_a_known_layer() -> None:
    layers = {_layer(p) for p in _modules()}
    assert layers <= set(RULES) | {"tools", "__init__"}, layers


def test_the_rules_catch_a_violation(tmp_path: Path) -> None:
    """The walk sees an import inside a function (the way a lazy import would hide)."""
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from sim_bridge.simulation import SimulatedRobot\n")
    assert _imports(module) == ["sim_bridge.simulation"]


def test_nothing_in_the_robot_stack_subscribes_to_ground_truth() -> None:
    """Ground truth (``ground_truth/*``) is for evaluation and monitors: no node of the stack reads it."""
    for path in sorted((ROOT / PACKAGE / "ros").rglob("*.py")):
        assert "ground_truth" not in path.read_text(), path


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def test_no_module_imports_one_that_imports_it_back() -> None:
    """The project's modules form no import cycle, lazy imports included (a cycle is two modules
    that are one concept, or a concept in the wrong one)."""
    files = {_module_name(p): p for p in _modules()}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        targets = set()
        for imported in _imports(path):
            # ``from a.b import c`` names module a.b.c when there is one, else a.b.
            while imported and imported not in files:
                imported = imported.rpartition(".")[0]
            if imported and imported != name:
                targets.add(imported)
        graph[name] = targets
    cycles = []
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*trail[trail.index(nxt) :], nxt]))
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for start in sorted(graph):
        if start not in state:
            visit(start, [start])
    assert not cycles, cycles
