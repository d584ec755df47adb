"""The ROS side's rooms: each executable runs a ``main`` of its own module (a graph node's in
handover.ros.nodes, a tool's in handover.ros.tools), every node is a ``<Name>Node`` class started
the same way, and no module under src/handover/ros spells a topic as an absolute name (a
namespace or a remap would not move it)."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROS = ROOT / "src" / "handover" / "ros"
# Executables that run on the robot PC's own Python (3.8) with ROS alone: one file each, no
# handover import, only these packages (and the standard library).
STANDALONE = {"franka_guard": {"math", "threading", "rospy", "sensor_msgs", "std_msgs", "trajectory_msgs"}}
EXECUTABLES = sorted(p.name for p in (ROOT / "nodes").iterdir() if p.is_file() and p.name not in STANDALONE)
COMMANDS = {"experiments": "handover.evaluation.experiments"}  # a library command, not a ROS room
MODULE_TOOLS = {"run"}  # started as ``python -m handover.ros.tools.run``, one run per process
NAME = re.compile(r"/\w[\w/]*")  # a whole absolute ROS name, e.g. "/event"
# Absolute names that are no topics, and must be absolute: where the launch puts the parameters,
# the parameter rospy reads for sim time, and caller ids.
ABSOLUTE = {
    ("params.py", "/handover"),
    ("tools/run.py", "/use_sim_time"),
    ("tools/bench_graph.py", "/use_sim_time"),
    ("tools/bench_graph.py", "/handover_bench"),
    ("tools/run.py", "/handover_run"),
    ("tools/make_scene_bag.py", "/make_scene_bag"),
    ("tools/rgbd_to_bag.py", "/rgbd_to_bag"),
}


def main_module(executable: Path) -> str:
    """The module whose ``main`` the executable imports."""
    found = [
        node.module
        for node in ast.walk(ast.parse(executable.read_text()))
        if isinstance(node, ast.ImportFrom) and any(a.name == "main" for a in node.names)
    ]
    assert len(found) == 1, f"{executable.name} imports main {len(found)} times"
    return found[0]


def absolute_names(source: str) -> list[str]:
    """The string literals of ``source`` that are whole absolute ROS names."""
    return [
        node.value
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and NAME.fullmatch(node.value)
    ]


@pytest.mark.parametrize("name", EXECUTABLES)
def test_executable_runs_the_main_of_its_room(name: str) -> None:
    module = main_module(ROOT / "nodes" / name)
    rooms = (f"handover.ros.nodes.{name}", f"handover.ros.tools.{name}")
    assert module == COMMANDS.get(name, module) and (name in COMMANDS or module in rooms), module
    assert callable(importlib.import_module(module).main)


@pytest.mark.parametrize("name", sorted(STANDALONE))
def test_standalone_executable_imports_only_ros(name: str) -> None:
    tree = ast.parse((ROOT / "nodes" / name).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert {m.split(".")[0] for m in imported} <= STANDALONE[name], imported


def test_every_room_module_is_an_executable() -> None:
    modules = {p.stem for room in ("nodes", "tools") for p in (ROS / room).glob("*.py") if p.stem != "__init__"}
    assert modules == set(EXECUTABLES) - set(COMMANDS) | MODULE_TOOLS


@pytest.mark.parametrize("path", sorted((ROS / "nodes").glob("[!_]*.py")), ids=lambda p: p.stem)
def test_node_is_a_class_started_by_main(path: Path) -> None:
    tree = ast.parse(path.read_text())
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef) and n.name.endswith("Node")}
    main = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "main")
    called = {ast.unparse(n.func) for n in ast.walk(main) if isinstance(n, ast.Call)}
    # spin: rospy.spin with the node's start-up objects frozen out of the garbage collector
    assert "rospy.init_node" in called and "spin" in called and "rospy.spin" not in called, called
    assert classes & called, f"main() builds none of {classes or 'no <Name>Node class'}"


def test_checker_finds_an_absolute_topic() -> None:
    source = (
        'Subscriber("/event", String, cb)\nPublisher("/3d_object_bb", B)\nPublisher(f"/{x}", S)\nlog("/state is x")'
    )
    assert absolute_names(source) == ["/event", "/3d_object_bb"]


@pytest.mark.parametrize("path", sorted(ROS.rglob("*.py")), ids=lambda p: str(p.relative_to(ROS)))
def test_no_absolute_topic_names(path: Path) -> None:
    rel = str(path.relative_to(ROS))
    names = [n for n in absolute_names(path.read_text()) if (rel, n) not in ABSOLUTE]
    assert not names, f"{rel} spells {names} absolutely: use handover.ros.topics (relative names)"
