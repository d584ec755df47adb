"""Two hosts on one machine: the lab's robot PC and handover machine in two network namespaces
joined by a veth pair, on one ROS master, as README "On the lab's Panda" sets them up.

The robot namespace runs the master and the fake robot PC (fake_robot_pc.launch: franka_ros's
controller, state publishers, gripper actions and franka_guard, on wall time); the handover
namespace runs ``reactive.launch sim:=false`` with a generated bag replayed restamped to now.
Each side has its own ROS_IP; an observer (test/two_hosts_probe.py) runs on either side.

1. No robot yet: panda_motion warns and tells ``robot_unavailable``, and sends no command;
   joint states stamped 0.3 s behind its clock are detected and said (``clock_offset``).
2. A whole handover: target_reached, the gripper's grasp goal, home, ``end``. While the arm
   moves toward the hand the link goes down for 2 s: on the robot side the arm stands still
   within 0.5 s (the guard brakes), and the handover resumes once the link is back.
(A grasp that holds nothing is test_motion_franka.py's, through the policy.)

Prints the cross-host figures (heartbeat and controller goal: stamp -> arrival, median and p95;
message rates). Needs root (ip netns); the namespaces go away even when a step fails. The graph
runs take the machine: run under ``flock /tmp/graph.lock``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from handover import config

BAG = "grasp_N_jenga_rest15_20s.bag"
BAG_ARGS = ["--trajectory", "N", "--object", "jenga", "--profile", "rest15", "--seed", "1", "--duration", "20"]
ROBOT_IP, HANDOVER_IP = "10.231.0.1", "10.231.0.2"
PROBE = Path(__file__).with_name("two_hosts_probe.py")
CFG = config.load()
STILL = 0.5  # [s] after the cut the arm must stand still within this, on the robot side
OFFSET = 0.3  # [s] the clock offset phase 1 fakes

pytestmark = [
    pytest.mark.skipif(shutil.which("roslaunch") is None, reason="needs the workspace: source build/env.sh"),
    pytest.mark.skipif(os.geteuid() != 0, reason="network namespaces need root"),
]


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    cached = Path(os.environ.get("HANDOVER_BAGS", tmp_path_factory.mktemp("bags"))) / BAG
    if not cached.exists():
        make = ["timeout", "300", "rosrun", "handover", "make_scene_bag", *BAG_ARGS, "-o", str(cached)]
        subprocess.run(make, check=True, capture_output=True)
    return cached


class Hosts:
    """Two namespaces, a veth pair, and the processes started in them (all ended by close())."""

    def __init__(self, logs: Path):
        tag = str(os.getpid())[-5:]
        self.robot, self.handover = f"horobot{tag}", f"hohand{tag}"
        self.robot_dev, self.handover_dev = f"vhr{tag}", f"vhh{tag}"
        self.logs = logs
        self.procs: list[subprocess.Popen] = []
        for ns in (self.robot, self.handover):
            self.ip("netns", "add", ns)
            self.ip("-n", ns, "link", "set", "lo", "up")
        self.ip("link", "add", self.robot_dev, "netns", self.robot, "type", "veth", "peer", "name", self.handover_dev,
                "netns", self.handover)  # fmt: skip
        for ns, dev, addr in ((self.robot, self.robot_dev, ROBOT_IP), (self.handover, self.handover_dev, HANDOVER_IP)):
            self.ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            self.ip("-n", ns, "link", "set", dev, "up")

    @staticmethod
    def ip(*args: str) -> None:
        subprocess.run(["ip", *args], check=True, capture_output=True)

    def env(self, ns: str) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in ("ROS_HOSTNAME", "ROS_IP", "ROS_MASTER_URI")}
        env["ROS_IP"] = ROBOT_IP if ns == self.robot else HANDOVER_IP
        env["ROS_MASTER_URI"] = f"http://{ROBOT_IP}:11311"
        env["ROS_LOG_DIR"] = str(self.logs / "ros")
        return env

    def start(self, ns: str, name: str, *cmd: str) -> subprocess.Popen:
        log = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(
            ["ip", "netns", "exec", ns, *cmd], env=self.env(ns), stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
        self.procs.append(proc)
        return proc

    def run(self, ns: str, *cmd: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
        full = ["ip", "netns", "exec", ns, *cmd]
        return subprocess.run(full, env=self.env(ns), capture_output=True, text=True, timeout=timeout)

    def wait_master(self, timeout: float = 30.0) -> None:
        check = [sys.executable, "-c", "import rosgraph, sys; sys.exit(0 if rosgraph.is_master_online() else 1)"]
        deadline = time.monotonic() + timeout
        while self.run(self.handover, *check).returncode != 0:
            assert time.monotonic() < deadline, "the master in the robot namespace is not reachable"
            time.sleep(0.5)

    def stop(self, proc: subprocess.Popen, timeout: float = 20.0) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def close(self) -> None:
        for proc in reversed(self.procs):
            self.stop(proc)
        for ns in (self.robot, self.handover):
            subprocess.run(["ip", "netns", "pids", ns], capture_output=True)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def probe(hosts: Hosts, ns: str, out: Path, *args: str) -> subprocess.Popen:
    cmd = [sys.executable, str(PROBE), "--out", str(out), *args]
    return hosts.start(ns, out.stem, *cmd)


def wait_file(proc: subprocess.Popen, path: Path, timeout: float) -> dict:
    """The probe's record once it has ended (by itself within ``timeout``, else on SIGINT; a
    loaded machine may take a while to shut rospy down), or {} when it wrote none."""
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return json.loads(path.read_text()) if path.exists() else {}


def figures(values: list[float]) -> str:
    if not values:
        return "none"
    ms = 1000 * np.asarray(values)
    return f"median {np.median(ms):.2f} ms, p95 {np.percentile(ms, 95):.2f} ms (n={len(ms)})"


def rate(rows: list) -> float:
    t = [r[0] for r in rows]
    return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0


def first(events: list, name: str, after: float = -np.inf) -> float | None:
    return next((t for t, e in events if e == name and t > after), None)


@pytest.fixture
def hosts(tmp_path):
    logs = Path(os.environ.get("HANDOVER_RESULTS", tmp_path)) / "two_hosts"
    logs.mkdir(parents=True, exist_ok=True)
    h = Hosts(logs)
    try:
        yield h
    finally:
        h.close()
    leftovers = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert h.robot not in leftovers and h.handover not in leftovers, "a namespace was left behind"


def test_two_hosts_handover_link_cut_and_failures(hosts, bag):
    logs = hosts.logs
    hosts.start(hosts.robot, "roscore", "roscore", "-p", "11311")
    hosts.wait_master()

    # 1. No robot PC: warning + robot_unavailable and no command; a clock offset is said.
    yaml = str(Path(__file__).resolve().parents[1] / "config" / "handover.yaml")
    assert hosts.run(hosts.handover, "rosparam", "load", yaml, "/handover").returncode == 0
    hosts.run(hosts.handover, "rosparam", "set", "/handover/motion/robot/interface", "franka")
    hosts.run(hosts.handover, "rosparam", "set", "/handover/motion/robot/server_timeout", "3.0")
    out = logs / "probe_offset.json"
    offset = probe(hosts, hosts.robot, out, "--role", "offset", "--offset", str(OFFSET), "--duration", "14")
    motion = hosts.start(hosts.handover, "panda_motion_alone", "rosrun", "handover", "panda_motion")
    seen = wait_file(offset, out, 30)
    hosts.stop(motion)
    assert seen, f"the offset probe wrote nothing ({out.stem}.log)"
    names = [e for _, e in seen["events"]]
    log = (logs / "panda_motion_alone.log").read_text()
    assert "robot_unavailable" in names, f"no robot_unavailable; events {names}; log:\n{log[-2000:]}"
    assert "The arm will not move" in log
    assert seen["goals"] == [] and seen["commands"] == [], "commands went out with no robot"
    assert "clock_offset" in names, f"a {OFFSET} s clock offset went unnoticed: {names}"
    assert "robot's clock is 0.3" in log and "behind" in log, log[-2000:]

    # 2. The robot PC, then the handover machine with the bag: a whole handover, the link cut.
    width = 0.025  # the Jenga block across the fingers (1.5 x 2.5 x 7.4 cm, grasped across its width)
    hosts.start(hosts.robot, "fake_robot_pc", "roslaunch", "handover", "fake_robot_pc.launch", f"object:={width}")
    out = logs / "probe_robot.json"
    robot = probe(hosts, hosts.robot, out, "--role", "robot", "--dev", hosts.robot_dev, "--duration", "90")
    here_out = logs / "probe_handover.json"
    here = probe(hosts, hosts.handover, here_out, "--role", "handover", "--duration", "90")
    time.sleep(3.0)
    launch = hosts.start(
        hosts.handover, "reactive", "roslaunch", "handover", "reactive.launch", "sim:=false", f"bag:={bag}"
    )
    seen = wait_file(robot, out, 90)
    hosts.stop(launch)
    assert seen, f"the robot PC's probe wrote nothing ({out.stem}.log)"
    other = wait_file(here, here_out, 10)  # its rates are figures only
    events = seen["events"]
    names = [e for _, e in events]
    cut, restored = seen["cut"], seen["restored"]
    assert cut is not None, f"the arm never moved toward the hand: {names}"
    assert restored is not None
    reached = first(events, "target_reached", after=restored)
    end = first(events, "end", after=restored)
    assert reached is not None and end is not None, f"no whole handover after the link came back: {names}"
    grasps = [g for g in seen["grasps"] if g[0] > reached - 0.5]
    assert grasps and grasps[0][0] < end, f"no grasp goal between target_reached and end: {seen['grasps']}"
    before, since = [g for g in seen["goals"] if g[0] < cut], [g for g in seen["goals"] if g[0] > restored]
    assert before and since, (
        f"{len(before)} follow_joint_trajectory goals before the cut and {len(since)} after it: the arm's "
        f"trajectories went on the command topic ({len(seen['commands'])}), though the controller's action answers"
    )
    arm = np.array([(t, s) for t, _, s, _ in seen["arm"]])
    after = arm[(arm[:, 0] > cut + STILL) & (arm[:, 0] < restored)]
    assert len(after) and np.max(after[:, 1]) < CFG.faults.stop_speed, (
        f"the arm still moved {STILL} s after the cut: {np.max(after[:, 1]) if len(after) else '-'} rad/s"
    )
    home = np.array(CFG.motion.home)
    at_end = np.array(next(q for t, _, _, q in reversed(seen["arm"]) if t <= end)[:7])
    assert np.max(np.abs(at_end - home)) < 2 * CFG.motion.home_tolerance, "the arm was not home at end"

    # The figures leave out what was sent while the link was down or TCP was still retrying.
    back = next(a for a, s in seen["beats"] if a > restored and a - s < 0.05)
    beats = [a - s for a, s in seen["beats"] if not cut - 0.1 <= s <= back]
    goals = [a - s for a, s, _, _ in seen["goals"] if not cut - 0.1 <= s <= back]
    lead = [start - a for a, s, start, n in seen["goals"] if n and not cut - 0.1 <= s <= back]
    stand = arm[(arm[:, 0] > cut) & (arm[:, 1] < CFG.faults.stop_speed)]
    print(
        "\ntwo hosts (veth, one master):"
        f"\n  heartbeat stamp -> arrival at the robot PC: {figures(beats)}"
        f"\n  controller goal stamp -> arrival at the fake controller: {figures(goals)}"
        f"\n  command start - arrival (lead left): {figures(lead)}"
        f"\n  rates: arm joint states {rate(seen['arm']):.1f} Hz at the robot PC, /joint_states "
        f"{rate(other.get('joint_states', [])):.1f} Hz and camera {rate(other.get('camera', [])):.1f} Hz "
        "at the handover machine, "
        f"heartbeat {rate([b for b in seen['beats'] if b[0] < cut]):.1f} Hz"
        f"\n  link cut: arm still {stand[0, 0] - cut:.3f} s after the cut; target_reached "
        f"{reached - restored:.2f} s and end {end - restored:.2f} s after the link came back "
        f"(messages flow again {back - restored:.2f} s after it)"
    )
    (logs / "figures.json").write_text(
        json.dumps({"heartbeat_ms": 1000 * np.median(beats), "goal_ms": 1000 * np.median(goals)})
    )
