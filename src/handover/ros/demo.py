"""``rosrun handover demo``: the README's main job.

Starts ``reactive.launch`` on a private ROS master, drives it and prints a summary of what the
graph did. Today the graph holds the state machine only, so the demo plays the events a
handover produces and shows the states it went through; it says so in its output.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

import rospy
from std_msgs.msg import String

HANDOVER_EVENTS = ["start", "hand_seen", "object_seen", "motion_started", "hand_moved", "motion_started",
                   "near_target", "target_reached", "end", "start"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def main() -> None:
    port = _free_port()
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{port}"
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "handover", "reactive.launch"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        rospy.init_node("handover_demo", anonymous=True, disable_signals=True)
        states: list[str] = []
        rospy.Subscriber("state", String, lambda m: states.append(m.data))
        events = rospy.Publisher("event", String, queue_size=10)
        deadline = time.monotonic() + 30.0
        while not states and time.monotonic() < deadline and launch.poll() is None:
            time.sleep(0.1)
        if not states:
            sys.exit(f"demo: the graph did not come up:\n{launch.stderr.read() if launch.poll() is not None else ''}")
        while events.get_num_connections() == 0:
            time.sleep(0.05)
        for event in HANDOVER_EVENTS:
            events.publish(event)
            time.sleep(0.1)
        time.sleep(0.5)
        print("demo: reactive.launch started the fsm node; the perception and motion nodes are not in the graph yet,")
        print("demo: so the events of one reactive handover were published by hand:")
        print("  events: " + " ".join(HANDOVER_EVENTS))
        print("  states: " + " -> ".join(states))
    finally:
        launch.terminate()
        launch.wait(timeout=20)
