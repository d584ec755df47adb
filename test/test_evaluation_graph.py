"""CI's two-bag subset of the experiments: short bags made at test time, run through the whole
graph by ``rosrun handover experiments`` in subprocesses (never a rospy node in this process)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from handover.evaluation.record import RunRecord

DURATION = 18.0  # [s] of scene per bag: the whole first visit (15 s) and the start of the second
OBJECTS = ("ball", "marker")
ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("roslaunch") is None, reason="needs the workspace: source build/env.sh")


def test_two_bags_through_the_graph_give_records_and_a_cell(tmp_path):
    bags, runs, out = tmp_path / "bags", tmp_path / "runs", tmp_path / "out"
    for obj in OBJECTS:
        subprocess.run(
            [
                "timeout",
                "120",
                "rosrun",
                "handover",
                "make_scene_bag",
                "--trajectory",
                "N",
                "--object",
                obj,
                "--profile",
                "rest15",
                "--seed",
                "1",
                "--duration",
                str(DURATION),
                "-o",
                str(bags / f"N_{obj}_rest15_s1.bag"),
            ],
            check=True,
            capture_output=True,
        )
    cmd = [
        "timeout",
        "400",
        sys.executable,
        str(ROOT / "nodes" / "experiments"),
        "--exp",
        "2",
        "--occlusion",
        "no",
        "--strategy",
        "reactive",
        "--trajectories",
        "N",
        "--objects",
        *OBJECTS,
        "--bags",
        str(bags),
        "--runs",
        str(runs),
        "--out",
        str(out),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "[2/2]" in done.stdout
    for obj in OBJECTS:
        record = RunRecord.load(runs / f"exp2_N_{obj}_reactive_cv_clear_thesis_r1.json")
        m = record.meta
        assert (m.ended, m.variant.mode, m.variant.strategy, m.variant.profile, m.variant.clear_view) == (
            "bag_end",
            "keep_reaching",
            "reactive",
            "thesis",
            True,
        )
        assert m.bag_end - m.bag_start == pytest.approx(DURATION, abs=0.2)
        assert abs(len(record.truth) - DURATION * 30) <= 2  # every frame's ground truth
        assert "hand_seen" in [name for _, name in record.events]
        assert len(record.tcp) > DURATION / 0.1  # the TCP sampled all along
        assert all(m.bag_start - 2.0 <= t <= m.bag_end + 2.0 for t, *_ in record.tcp)
    (cell,) = json.loads((out / "experiments.json").read_text())["cells"]
    v = cell["variant"]
    assert (cell["exp"], v["strategy"], v["occlusion"], cell["runs"]) == ("exp2", "reactive", False, 2)
    assert cell["total"] == 4 and 0 <= cell["reached"] <= 4  # two visits per bag
    assert cell["pose_computation"] is None or 0.0 <= cell["pose_computation"] < 5.0
    assert (out / "experiments.md").exists() and len(list((out / "plots").glob("*.png"))) == 3
    # a second call resumes: nothing to run again
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode == 0 and "0 to run" in again.stdout
