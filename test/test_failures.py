"""What a user reads when something is wrong: one line saying what and what to do, a non-zero
exit, no traceback; every tool's --help; launch arguments that are optional show as optional.

The roslaunch runs here stop while roslaunch reads the launch file (the input check is a
``<param command>``), before a master or a node starts; run this file under the graph lock all
the same (``flock /tmp/graph.lock python3 -m pytest test/test_failures.py``), as a check that
does not fire would start the graph.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rosbag
import yaml
from std_msgs.msg import String

from handover import config as config_mod
from handover.perception.hands import model_path
from handover.ros.tools import check_inputs

ROOT = Path(__file__).resolve().parents[1]
CFG = config_mod.load()
HAVE_BUNDLE = model_path(CFG.perception.hands).is_file()
# Every rosrun tool and the module it runs (run is started as python -m): the tools' room, and experiments.
TOOLS = {p.stem: f"handover.ros.tools.{p.stem}" for p in (ROOT / "src" / "handover" / "ros" / "tools").glob("[!_]*.py")}
TOOLS["experiments"] = "handover.evaluation.experiments"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def roslaunch(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["roslaunch", "-p", str(_free_port()), "handover", "reactive.launch", *args],
        capture_output=True,
        text=True,
        timeout=90,
        env=dict(os.environ, ROS_MASTER_URI="http://localhost:1"),  # never a user's master
    )


def said(result: subprocess.CompletedProcess, prefix: str) -> list[str]:
    """The lines of ``result`` that start with ``prefix``; no traceback anywhere."""
    out = result.stdout + result.stderr
    assert "Traceback" not in out, out
    return [line for line in out.splitlines() if line.startswith(prefix)]


def test_a_missing_bag_stops_roslaunch_with_one_line(tmp_path: Path) -> None:
    result = roslaunch(f"bag:={tmp_path / 'nope.bag'}")
    lines = said(result, "handover:")
    assert result.returncode != 0
    assert lines == [lines[0]] and f"{tmp_path / 'nope.bag'} does not exist" in lines[0], lines
    assert "make_scene_bag" in lines[0]  # what to do
    assert "started roslaunch server" not in result.stdout  # nothing was started


def test_a_bag_without_the_camera_topics_stops_roslaunch(tmp_path: Path) -> None:
    bag = tmp_path / "truth_only.bag"
    with rosbag.Bag(str(bag), "w") as b:
        b.write("/ground_truth", String(data="{}"))
    result = roslaunch(f"bag:={bag}")
    lines = said(result, "handover:")
    assert result.returncode != 0
    assert len(lines) == 1 and "/camera/color/image_raw" in lines[0] and "camera_topics:=" in lines[0], lines


def test_a_file_that_is_no_bag_is_named(tmp_path: Path) -> None:
    bag = tmp_path / "notes.bag"
    bag.write_text("not a bag")
    result = subprocess.run(["rosrun", "handover", "check_inputs", "--bag", str(bag)], capture_output=True, text=True)
    assert result.returncode == 1 and said(result, "handover:") == [
        f"handover: the bag {bag} cannot be read (This does not appear to be a bag file): "
        "pass a bag recorded with rosbag record"
    ]


def test_a_missing_hand_model_is_named(tmp_path: Path) -> None:
    data = yaml.safe_load(config_mod.default_path().read_text())
    data["perception"]["hands"]["model_path"] = str(tmp_path / "hand_landmarker.task")
    (tmp_path / "handover.yaml").write_text(yaml.safe_dump(data))
    result = subprocess.run(
        ["rosrun", "handover", "check_inputs", "--config", str(tmp_path / "handover.yaml")],
        capture_output=True,
        text=True,
    )
    lines = said(result, "handover:")
    assert result.returncode == 1
    assert len(lines) == 1 and "hand model" in lines[0] and "scripts/setup.sh" in lines[0], lines


def test_a_missing_panda_model_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    def not_installed():
        raise importlib.metadata.PackageNotFoundError("example-robot-data")

    monkeypatch.setattr("handover.motion.robot.panda_files", not_installed)
    found = check_inputs.problems(None, [], CFG)
    assert [p for p in found if "Panda" in p] == [
        "the Panda model (example-robot-data) is not installed: run scripts/setup.sh"
    ]


def test_the_demo_names_a_missing_panda_model_before_it_starts(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, tmp_path: Path
) -> None:
    def not_installed():
        raise importlib.metadata.PackageNotFoundError("example-robot-data")

    monkeypatch.setattr("handover.motion.robot.panda_files", not_installed)
    from handover.ros.tools import demo

    assert demo.main(["-o", str(tmp_path)]) == 1
    assert [line for line in capsys.readouterr().err.splitlines() if "Panda" in line] == [
        "demo: the Panda model (example-robot-data) is not installed: run scripts/setup.sh"
    ]
    assert list(tmp_path.iterdir()) == []  # no bag made, no graph started


@pytest.mark.skipif(not HAVE_BUNDLE, reason="HandLandmarker bundle missing (scripts/setup.sh)")
def test_the_checker_passes_the_live_camera_with_everything_installed() -> None:
    result = subprocess.run(["rosrun", "handover", "check_inputs"], capture_output=True, text=True)
    assert (result.returncode, result.stdout, result.stderr) == (0, "ok\n", "")


def test_make_scene_bag_check_of_a_missing_bag_is_one_line(tmp_path: Path) -> None:
    result = subprocess.run(
        ["rosrun", "handover", "make_scene_bag", "--check", str(tmp_path / "nope.bag")], capture_output=True, text=True
    )
    assert result.returncode == 1
    assert len(said(result, "make_scene_bag:")) == 1 and result.stdout == ""


def test_launch_arguments_with_a_default_show_as_optional() -> None:
    out = subprocess.run(
        ["roslaunch", "--ros-args", "handover", "reactive.launch"], capture_output=True, text=True, check=True
    ).stdout
    assert "Required Arguments" not in out, out
    assert all(f"  {name} (default" in out for name in ("bag", "camera_prefix", "reactive_thr")), out


def _parser_of(module_name: str, monkeypatch: pytest.MonkeyPatch) -> argparse.ArgumentParser:
    """The parser the tool's main builds (stopped at parse_args)."""
    built: list[argparse.ArgumentParser] = []

    def capture(self: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        built.append(self)
        raise SystemExit(0)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    monkeypatch.setattr(sys, "argv", [module_name])
    with pytest.raises(SystemExit):
        importlib.import_module(module_name).main()
    return built[0]


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_every_tool_describes_every_option(tool: str, monkeypatch: pytest.MonkeyPatch) -> None:
    parser = _parser_of(TOOLS[tool], monkeypatch)
    assert parser.description
    undescribed = [a.dest for a in parser._actions if not (a.help or "").strip()]
    assert undescribed == []


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_every_tool_answers_help(tool: str) -> None:
    command = [sys.executable, "-m", TOOLS[tool]] if tool == "run" else ["rosrun", "handover", tool]
    result = subprocess.run([*command, "--help"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage:")


@pytest.mark.parametrize("executable", ["pose_planner", "panda_motion", "make_scene_bag"])
def test_ctrl_c_stops_without_a_traceback(executable: str, tmp_path: Path) -> None:
    """SIGINT while a node imports or waits for a master (none is up), or while a tool works."""
    args = ["-o", str(tmp_path / "x.bag")] if executable == "make_scene_bag" else []
    proc = subprocess.Popen(
        ["rosrun", "handover", executable, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=dict(os.environ, ROS_MASTER_URI=f"http://localhost:{_free_port()}"),
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # a shell's background job ignores it
    )
    time.sleep(4.0)
    os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out
    assert proc.returncode in (0, 130, -signal.SIGINT), out
