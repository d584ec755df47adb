"""The nodes' last-resort guard and liveness counts (handover.ros.health), without a master."""

from __future__ import annotations

import re
import threading
from pathlib import Path

import message_filters
import pytest
import rospy
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from handover.config import load
from handover.ros.health import Liveness, NodeHealth, kind, non_finite


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _stamped(t: float) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.header.stamp = rospy.Time.from_sec(t)
    return msg


def test_a_synchroniser_whose_callback_raises_keeps_calling_it_through_the_guard():
    # Debian's message_filters take their lock without try/finally: one exception escaping the
    # registered callback would leave it held, and the node would never see a frame again.
    rospy.rostime.set_rostime_initialized(True)  # wall time, as init_node leaves it without /use_sim_time
    health = NodeHealth("test_node", load().liveness)
    inputs = [message_filters.SimpleFilter(), message_filters.SimpleFilter()]
    sync = message_filters.TimeSynchronizer(inputs, 10)
    calls = []

    def on_pair(a: Vector3Stamped, b: Vector3Stamped) -> None:
        calls.append(a.header.stamp.to_sec())
        if len(calls) == 1:
            raise RuntimeError("a bug in the node")

    sync.registerCallback(health.guard(on_pair, "pair"))

    def feed() -> None:
        for t in (1.0, 2.0, 3.0):
            for f in inputs:
                f.signalMessage(_stamped(t))

    worker = threading.Thread(target=feed, daemon=True)
    worker.start()
    worker.join(timeout=5.0)
    assert not worker.is_alive(), "the synchroniser's lock stayed held"
    assert calls == [1.0, 2.0, 3.0]
    report = health.liveness.report()
    assert report["received"] == {"pair": 3} and report["answered"] == 2
    assert sum(report["errors"].values()) == 1


def test_a_node_that_refuses_everything_reports_a_stall_and_recovers_on_an_answer():
    clock = Clock()
    live = Liveness("n", stall_after=3.0, clock=clock)
    for k in range(40):
        clock.now = k * 0.1
        live.receive("/camera/color/image_raw")
        live.refuse("/camera/color/image_raw", f"size 0x{k} outside 1..4096 px")
    clock.now = 4.0
    report = live.report()
    assert report["stalled"] and report["stalled_for"] == 4.0
    assert report["refused"] == {"/camera/color/image_raw": {kind("size 0x0 outside 1..4096 px"): 40}}
    live.receive("/camera/color/image_raw")
    live.answer()
    assert not live.report()["stalled"]


def test_an_idle_node_is_not_stalled():
    clock = Clock()
    live = Liveness("n", stall_after=3.0, clock=clock)
    live.receive("/event")
    live.answer()
    clock.now = 100.0
    assert not live.report()["stalled"]


def test_non_finite_fields_are_found_anywhere_in_a_message():
    pose = PoseStamped()
    pose.pose.orientation.w = 1.0
    assert non_finite(pose) is None
    pose.pose.orientation.x = float("nan")
    assert non_finite(pose) == "pose.orientation.x"
    traj = JointTrajectory(points=[JointTrajectoryPoint(positions=[0.0] * 7) for _ in range(3)])
    assert non_finite(traj) is None
    traj.points[2].velocities = [0.0] * 6 + [float("inf")]
    assert non_finite(traj) == "points[2].velocities"


def test_reasons_differing_only_in_their_numbers_are_one_kind():
    assert kind("fx 1e+07 px outside 50..20000") == kind("fx 3.5e6 px outside 50..20000")
    assert kind("empty frame_id") != kind("frame_id '/x' starts with '/'")


ROS = Path(__file__).resolve().parents[1] / "src" / "handover" / "ros"
UNGUARDED = re.compile(r"rospy\.(Subscriber|Timer|Publisher)\(|\.registerCallback\(")
# The stand-in for franka_ros's robot PC is the robot's side, not the handover graph's; the
# realsense driver has no inputs to guard (it publishes what its own thread reads from the device).
NOT_GRAPH = {"fake_robot_pc.py", "realsense.py"}


@pytest.mark.parametrize(
    "path",
    sorted(p for p in (ROS / "nodes").glob("*.py") if p.name not in NOT_GRAPH) + [ROS / "perception_io.py"],
    ids=lambda p: p.name,
)
def test_every_node_subscribes_times_and_publishes_through_its_guard(path):
    # a callback registered past NodeHealth would run unguarded: one exception could end a
    # timer's thread or leave a synchroniser's lock held
    assert not UNGUARDED.findall(path.read_text()), f"{path.name} registers a callback without NodeHealth"


def test_spin_freezes_what_the_node_built_before_it(monkeypatch):
    """A full collection then skips the models and planners a node built at start-up (a pause
    that would hold back its messages)."""
    import gc

    import rospy

    from handover.ros.entry import spin

    built = [[i] for i in range(1000)]
    monkeypatch.setattr(rospy, "spin", lambda: None)
    try:
        spin()
        assert gc.get_freeze_count() >= len(built)
    finally:
        gc.unfreeze()
