"""``catkin_make install`` gives a space that runs a handover on its own.

The repository is built into a temporary workspace and installed, in an environment that knows
only Debian's ROS (no devel space of ours), with the arguments scripts/setup.sh passes. From the
install space alone (its setup.bash; the venv comes first on PATH through its env hook), the
package is imported from it, make_scene_bag makes a short bag (the installed palm photo), and
reactive.launch plays it through the whole graph (the installed config, MediaPipe bundle and
Panda model) until the arm reports ``target_reached``.

A graph run: hold the lock (``flock /tmp/graph.lock python3 -m pytest test/test_install_space.py``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from handover.perception.hands import BUNDLES

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
# Enough scene for the first reach: rest15 holds the hand at its first mark for the first 15 s.
BAG_ARGS = ["--trajectory", "N", "--object", "jenga", "--profile", "rest15", "--seed", "1", "--duration", "12"]

pytestmark = pytest.mark.skipif(shutil.which("catkin_make") is None, reason="needs catkin (scripts/setup.sh)")


def _clean_env(tmp: Path) -> dict[str, str]:
    """A login-like environment: no workspace sourced, ROS logs under ``tmp``."""
    return {
        "HOME": os.environ.get("HOME", str(tmp)),
        "LANG": "C.UTF-8",
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "ROS_HOME": str(tmp / "ros"),
        "ROS_HOSTNAME": "localhost",
    }


def _in_space(space: Path, command: str, tmp: Path, timeout: float) -> subprocess.CompletedProcess:
    """``command`` in a bash that has sourced only the install space's setup.bash."""
    script = f"source {space}/setup.bash && {command}"
    return subprocess.run(
        ["bash", "-c", script], env=_clean_env(tmp), cwd=tmp, capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture(scope="module")
def install_space(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("ws")
    env = _clean_env(ws)
    subprocess.run(["bash", str(ROOT / "scripts" / "source_space.sh"), str(ws / "src")], env=env, check=True)
    make = [
        "catkin_make",
        "-C",
        str(ws),
        "install",
        f"-DCMAKE_INSTALL_PREFIX={ws / 'install'}",
        f"-DPYTHON_EXECUTABLE={sys.executable}",
        "-DCATKIN_ENABLE_TESTING=OFF",
        f"-Dhandover_HAND_BUNDLES={';'.join(str(BUILD / 'models' / name) for name in BUNDLES.values())}",
        f"-Dhandover_PANDA_SHIM={BUILD / 'share' / 'example-robot-data'}",
    ]
    done = subprocess.run(make, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return ws / "install"


def test_the_install_space_holds_its_files(install_space):
    share = install_space / "share" / "handover"
    for name in ("config/handover.yaml", "launch/reactive.launch", "rviz/handover.rviz", "data/hands/hand0.jpg"):
        assert (share / name).is_file() and not (share / name).is_symlink(), name
    for name in BUNDLES.values():
        assert (share / "models" / name).is_file(), name
    assert (install_space / "share" / "example-robot-data" / "robots" / "panda_description").is_dir()
    for vendored in ("control_msgs", "franka_gripper"):
        if (BUILD / "src" / vendored).exists():  # set-up built it: the real one is not installed
            assert (install_space / "share" / vendored / "package.xml").is_file(), vendored


def test_the_package_runs_from_the_install_space(install_space, tmp_path):
    probe = "import handover.ros.tools.run, handover.config as c; print(handover.__file__); print(c.package_dir())"
    where = _in_space(install_space, f"python3 -c '{probe}'", tmp_path, 120)
    assert where.returncode == 0, where.stderr
    module, package = where.stdout.split()
    assert Path(module).is_relative_to(install_space) and Path(package) == install_space / "share" / "handover"


@pytest.fixture(scope="module")
def bag(install_space, tmp_path_factory) -> Path:
    """A short scene made by the installed make_scene_bag (removed afterwards: a few hundred MB)."""
    tmp = tmp_path_factory.mktemp("bag")
    path = tmp / "N_jenga_rest15_s1.bag"
    made = _in_space(install_space, f"rosrun handover make_scene_bag {' '.join(BAG_ARGS)} -o {path}", tmp, 300)
    assert made.returncode == 0, made.stdout[-2000:] + made.stderr[-2000:]
    yield path
    path.unlink(missing_ok=True)


def test_a_bag_plays_from_the_install_space_to_target_reached(install_space, bag, tmp_path):
    record, log = tmp_path / "record.json", tmp_path / "launch.log"
    ran = _in_space(
        install_space, f"python3 -m handover.ros.tools.run {bag} -o {record} --mode grasp --log {log}", tmp_path, 400
    )
    assert record.exists(), ran.stdout[-2000:] + ran.stderr[-2000:] + log.read_text()[-3000:]
    events = [e[1] for e in json.loads(record.read_text())["events"]]
    assert "target_reached" in events, f"events {events}; see {log}"
