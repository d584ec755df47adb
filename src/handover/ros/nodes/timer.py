"""The ``timer`` node: the retreat timer (thesis Algorithm 7) and the timing figures (SPEC 9).

A rospy.Timer (``timer.period``) ticks :class:`~handover.timer.RetreatTimer`, so the retreat
happens ``retreat_delay`` after TRACKING was lost even when no event arrives (the original
only checked on events). ``handover_timing`` carries one JSON ``std_msgs/String`` per
figure as it is measured (:class:`~handover.timer.HandoverTiming` defines them).
"""

from __future__ import annotations

import json
import threading

import rospy
from std_msgs.msg import String

from handover.fsm import State, parse_event
from handover.ros import topics
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.timer import HandoverTiming, RetreatTimer

NAME = "timer"


class TimerNode:
    def __init__(self) -> None:
        config = load_config()
        self.cfg = cfg = config.timer
        self.health = health = NodeHealth(NAME, config.liveness)
        self.retreat = RetreatTimer(cfg.retreat_delay)
        self.timing = HandoverTiming()
        self.lock = threading.Lock()
        self.event_pub = health.publisher(topics.EVENT, String, queue_size=10)
        self.timing_pub = health.publisher(topics.TIMING, String, queue_size=10)
        self.state_topic = health.subscribe(topics.STATE, String, self.on_state, queue_size=100).resolved_name
        health.subscribe(topics.EVENT, String, self.on_event, queue_size=100)
        self.timer = health.timer(cfg.period, self.on_tick, reset=True)
        rospy.loginfo(f"timer: retreat after {cfg.retreat_delay} s, checked every {cfg.period} s")

    def on_state(self, msg: String) -> None:
        try:
            state = State(msg.data.strip())
        except ValueError:
            self.health.refuse(self.state_topic, f"unknown state {msg.data[:40]!r}")
            return
        with self.lock:
            self.retreat.on_state(state, rospy.get_time())

    def on_event(self, msg: String) -> None:
        event = parse_event(msg.data)
        if event is None:
            return  # the fsm node already warns about unknown events
        with self.lock:
            figure = self.timing.on_event(event, rospy.get_time())
        if figure is not None:
            rospy.loginfo(f"timer: cycle {figure['cycle']} {figure['figure']} {figure['seconds']:.3f} s")
            self.timing_pub.publish(String(json.dumps(figure)))

    def on_tick(self, _: rospy.timer.TimerEvent) -> None:
        with self.lock:
            cause, event = self.retreat.cause, self.retreat.tick(rospy.get_time())
        if event is not None:
            rospy.loginfo(f"timer: TRACKING left through {cause} {self.cfg.retreat_delay} s ago: {event.value}")
            self.event_pub.publish(String(event.value))


def main() -> None:
    rospy.init_node(NAME)
    TimerNode()
    spin()
