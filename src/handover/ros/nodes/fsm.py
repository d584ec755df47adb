"""The ``fsm`` node: ``event`` in, ``state`` out (latched, only when it changes).

With ``~autostart`` it sends itself ``start`` once every node named in ``~wait_for`` listens
to ``state``, so a launched graph begins in IDLE without anyone typing the first event, and
no node misses it. The wait uses wall time: under ``/use_sim_time`` the clock only runs once
the bag plays.
"""

from __future__ import annotations

import threading
import time

import rosgraph
import rospy
from std_msgs.msg import String

from handover.fsm import NOTICES, Event, StateMachine, parse_event
from handover.ros import topics
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config

NAME = "fsm"


def _listeners(topic: str) -> set[str]:
    """The nodes subscribed to ``topic``, from the master."""
    _, subscribers, _ = rosgraph.Master(rospy.get_name()).getSystemState()
    return next((set(nodes) for name, nodes in subscribers if name == topic), set())


class FsmNode:
    def __init__(self) -> None:
        config = load_config()
        cfg = config.fsm
        self.health = health = NodeHealth(NAME, config.liveness)
        self.machine = StateMachine.from_config(reaching=cfg.reaching, keep_reaching=cfg.keep_reaching)
        self.lock = threading.Lock()
        self.state_pub = health.publisher(topics.STATE, String, queue_size=10, latch=True)
        self.state_pub.publish(String(self.machine.state.value))
        self.event_topic = health.subscribe(topics.EVENT, String, self.on_event, queue_size=100).resolved_name
        state = self.machine.state.value
        rospy.loginfo(f"fsm: started in {state} (reaching={cfg.reaching}, keep_reaching={cfg.keep_reaching})")
        if rospy.get_param("~autostart", False):
            wait_for = {rospy.resolve_name(n) for n in rospy.get_param("~wait_for", [])}
            timeout = float(rospy.get_param("~wait_timeout", 60.0))
            threading.Thread(target=health.guard(self.autostart), args=(wait_for, timeout), daemon=True).start()

    def handle(self, event: Event) -> None:
        with self.lock:
            before = self.machine.state
            if self.machine.handle(event):
                rospy.loginfo(f"fsm: {before.value} -{event.value}-> {self.machine.state.value}")
                self.state_pub.publish(String(self.machine.state.value))
            elif event in NOTICES:
                rospy.loginfo_throttle(5.0, f"fsm: {event.value} in {before.value} (no transition)")
            else:
                rospy.logdebug(f"fsm: {event.value} ignored in {before.value}")

    def on_event(self, msg: String) -> None:
        event = parse_event(msg.data)
        if event is None:
            self.health.refuse(self.event_topic, f"unknown event {msg.data[:40]!r}")
        else:
            self.handle(event)

    def autostart(self, wait_for: set[str], timeout: float) -> None:
        """``start`` once ``wait_for`` all listen to the state topic, or after ``timeout`` s of wall time."""
        state_topic = self.state_pub.resolved_name
        deadline = time.monotonic() + timeout
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            missing = wait_for - _listeners(state_topic)
            if not missing:
                break
            time.sleep(0.2)
        else:
            if not rospy.is_shutdown():
                rospy.logwarn(f"fsm: starting although {sorted(missing)} do not listen to {state_topic} yet")
        self.handle(Event.START)


def main() -> None:
    rospy.init_node(NAME)
    FsmNode()
    spin()
