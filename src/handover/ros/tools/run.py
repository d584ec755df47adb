"""Run one bag through the whole graph and record what it did: ``run_bag`` -> RunRecord.

``launch/reactive.launch`` (with the experiments' arguments) is started as a
subprocess on a private ROS master (a free port of its own), so runs never see each other or a
user's master. This process records /event, /state, the controller's commands, the targets,
the gripper TCP (forward kinematics of /joint_states, the motion library's PandaRobot) with the
joint positions and velocities it came from, when each /person_geometry arrived, and
/handover_timing with rospy, in sim (= bag) time. The player is required in reactive.launch, so
the launch exits when the bag has played; a wall-clock timeout catches a graph that hangs. The
ground truth is read from the bag file afterwards.

rospy allows one init_node per process (PLATFORM.md): call ``run_bag`` once per process. The
experiments runner starts ``python -m handover.ros.tools.run`` for every run.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import rosbag
import rosgraph
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from handover import config as config_mod
from handover.config import Config
from handover.evaluation.record import (
    Command,
    JointSample,
    PersonArrival,
    RunMeta,
    RunRecord,
    Stamped,
    Target,
    TcpSample,
    TruthFrame,
)
from handover.evaluation.variant import Variant
from handover.motion.robot import ARM_JOINTS, PandaRobot
from handover.msg import PersonGeometry, PoseStampedTyped
from handover.ros import topics
from handover.ros.convert import msg_to_trajectory
from handover.ros.entry import quiet_interrupt
from handover.ros.tools import check_inputs
from handover.ros.tools.make_scene_bag import GROUND_TRUTH


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def bag_facts(bag: Path) -> tuple[str, str, str]:
    """(trajectory, object, scene profile) from make_scene_bag's name ``N_marker_rest15_s1.bag``."""
    parts = bag.stem.split("_")
    return (parts[0], parts[1], parts[2]) if len(parts) == 4 else ("?", "?", "?")


def read_truth(bag: Path) -> tuple[list[TruthFrame], float, float]:
    """The /ground_truth frames and the bag's first and last time; the hand's keypoints to 0.1 mm."""
    rows = []
    with rosbag.Bag(str(bag)) as b:
        start, end = b.get_start_time(), b.get_end_time()
        for _, msg, t in b.read_messages(topics=[GROUND_TRUTH]):
            gt = json.loads(msg.data)
            ox, oy, oz = gt["object"]["position"]
            vx, vy, vz = gt.get("velocity", (0.0, 0.0, 0.0))
            keypoints = np.round(gt.get("keypoints", []), 4).tolist()
            rows.append(TruthFrame(t.to_sec(), gt["mark"], gt["resting"], ox, oy, oz, vx, vy, vz, keypoints))
    return rows, start, end


class Recorder:
    """The subscribers; every callback appends to the record under one lock."""

    def __init__(self, config: Config, record: RunRecord):
        self.record = record
        self.lock = threading.Lock()
        self.robot = PandaRobot(config.motion)
        self.tcp_period = config.evaluation.tcp_period
        self.last_tcp = -float("inf")
        rospy.Subscriber(topics.EVENT, String, self.on_event, queue_size=100)
        rospy.Subscriber(topics.STATE, String, self.on_state, queue_size=100)
        rospy.Subscriber(topics.TIMING, String, self.on_timing, queue_size=100)
        rospy.Subscriber(config.motion.command_topic, JointTrajectory, self.on_command, queue_size=20)
        rospy.Subscriber(topics.TARGET_TYPED, PoseStampedTyped, self.on_target, queue_size=20)
        rospy.Subscriber(topics.JOINT_STATES, JointState, self.on_joints, queue_size=50)
        rospy.Subscriber(topics.PERSON, PersonGeometry, self.on_person, queue_size=20)

    def on_event(self, msg: String) -> None:
        with self.lock:
            self.record.events.append(Stamped(t=rospy.get_time(), name=msg.data))

    def on_state(self, msg: String) -> None:
        with self.lock:
            self.record.states.append(Stamped(t=rospy.get_time(), name=msg.data))

    def on_timing(self, msg: String) -> None:
        try:
            figure = json.loads(msg.data)
        except json.JSONDecodeError:
            rospy.logwarn_throttle(5.0, "run: /handover_timing message is not JSON: ignored")
            return
        with self.lock:
            self.record.timing.append({"t": rospy.get_time(), **figure})

    def on_command(self, msg: JointTrajectory) -> None:
        now, wall = rospy.get_time(), time.monotonic()
        try:
            traj = msg_to_trajectory(msg, ARM_JOINTS)
        except ValueError as err:
            rospy.logwarn_throttle(5.0, f"run: malformed trajectory command not recorded: {err}")
            return
        if traj is None:
            row = Command(t=now, wall=wall, points=0, duration=0.0)
        else:
            with self.lock:
                gx, gy, gz = map(float, self.robot.tcp(traj.positions[-1])[:3, 3])
            row = Command(t=now, wall=wall, points=len(traj.times), duration=float(traj.times[-1]), gx=gx, gy=gy, gz=gz)
        with self.lock:
            self.record.commands.append(row)

    def on_target(self, msg: PoseStampedTyped) -> None:
        p = msg.posestamped.pose.position
        with self.lock:
            self.record.targets.append(Target(t=rospy.get_time(), wall=time.monotonic(), x=p.x, y=p.y, z=p.z))

    def on_person(self, msg: PersonGeometry) -> None:
        with self.lock:
            self.record.person.append(PersonArrival(t=rospy.get_time(), stamp=msg.header.stamp.to_sec()))

    def on_joints(self, msg: JointState) -> None:
        now = rospy.get_time()
        if now - self.last_tcp < self.tcp_period:
            return
        index = {name: i for i, name in enumerate(msg.name)}
        if not all(n in index for n in ARM_JOINTS) or len(msg.position) < len(msg.name):
            return  # a gripper-only or malformed message
        q = np.array([msg.position[index[n]] for n in ARM_JOINTS])
        dq = [round(msg.velocity[index[n]], 5) for n in ARM_JOINTS] if len(msg.velocity) == len(msg.name) else []
        with self.lock:
            self.last_tcp = now
            x, y, z = map(float, self.robot.tcp(q)[:3, 3])
            self.record.tcp.append(TcpSample(t=now, x=x, y=y, z=z))
            self.record.joints.append(JointSample(t=now, q=np.round(q, 5).tolist(), dq=dq))


def _wait_for_master_param(name: str, timeout: float, launch: subprocess.Popen) -> None:
    """rospy reads /use_sim_time once, in init_node: the launch must have set it first."""
    master = rosgraph.Master("/handover_run")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and launch.poll() is None:
        try:
            if master.hasParam(name):
                return
        except OSError:
            pass  # the master is not up yet
        time.sleep(0.2)
    raise RuntimeError(f"the graph did not come up within {timeout} s (roslaunch exit code {launch.poll()})")


def run_bag(
    bag: str | Path, variant: Variant, config: Config | None = None, log: str | Path | None = None
) -> RunRecord:
    """Play ``bag`` through reactive.launch with ``variant`` and return what the graph did (once
    per process)."""
    cfg = config or config_mod.load()
    ev = cfg.evaluation
    bag = Path(bag).resolve()
    trajectory, obj, scene = bag_facts(bag)
    with rosbag.Bag(str(bag)) as b:
        bag_start, bag_end = b.get_start_time(), b.get_end_time()
    record = RunRecord(
        RunMeta(
            bag=bag.name,
            trajectory=trajectory,
            obj=obj,
            scene=scene,
            variant=variant,
            bag_start=bag_start,
            bag_end=bag_end,
        )
    )
    port = _free_port()
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{port}"
    args = [f"bag:={bag}", *variant.launch_args()]
    out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115 (closed below)
    began = time.monotonic()
    launch = subprocess.Popen(
        ["roslaunch", "-p", str(port), "handover", "reactive.launch", *args],
        stdout=out,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        _wait_for_master_param("/use_sim_time", ev.startup_timeout, launch)
        rospy.init_node("handover_run", anonymous=True, disable_signals=True)
        recorder = Recorder(cfg, record)
        limit = ev.startup_timeout + ev.run_timeout_factor * (bag_end - bag_start) / variant.rate
        record.meta.ended = "timeout"
        while time.monotonic() - began < limit:
            if launch.poll() is not None:
                record.meta.ended = "bag_end" if rospy.get_time() >= bag_end - ev.end_margin else "launch_exited"
                break
            if rospy.get_time() > bag_end + ev.end_margin:
                record.meta.ended = "bag_end"
                break
            time.sleep(0.1)
    finally:
        _stop(launch, ev.shutdown_timeout)
        if log:
            out.close()
    rospy.signal_shutdown("run over")
    with recorder.lock:
        record.meta.wall_seconds = time.monotonic() - began
        record.meta.load = os.getloadavg()[0]
    record.truth, _, _ = read_truth(bag)
    return record


def _stop(launch: subprocess.Popen, timeout: float) -> None:
    """SIGINT the launch (roslaunch then stops its nodes), SIGKILL its process group if it hangs."""
    if launch.poll() is None:
        launch.send_signal(signal.SIGINT)
    try:
        launch.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(launch.pid, signal.SIGKILL)
        launch.wait()


def main(argv: list[str] | None = None) -> int:
    """``python -m handover.ros.tools.run BAG -o RECORD.json [...]``: one run, one record."""
    p = argparse.ArgumentParser(prog="handover.ros.tools.run", description=main.__doc__)
    p.add_argument(
        "bag", type=Path, help="the bag to play (the RealSense topics; a generated one also has its ground truth)"
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="the run record (JSON) to write")
    p.add_argument("--log", type=Path, help="roslaunch's output goes here")
    Variant.add_arguments(p)
    a = p.parse_args(argv)
    cfg = config_mod.load()
    if check_inputs.complain("run", check_inputs.problems(a.bag, check_inputs.CAMERA_TOPICS, cfg)):
        return 1
    record = run_bag(a.bag, Variant.from_args(a), cfg, log=a.log)
    record.save(a.output)  # also a run cut short: meta.ended says so, and the report counts them
    return 0


if __name__ == "__main__":
    with quiet_interrupt():
        raise SystemExit(main())
