"""The ``fsm`` node: ``/event`` in, ``/state`` out (latched, only when it changes)."""

from __future__ import annotations

import rospy
from std_msgs.msg import String

from handover.fsm import StateMachine, parse_event
from handover.ros.params import load_config


def main() -> None:
    rospy.init_node("fsm")
    cfg = load_config().fsm
    machine = StateMachine.from_config(reaching=cfg.reaching, keep_reaching=cfg.keep_reaching)
    state_pub = rospy.Publisher("state", String, queue_size=10, latch=True)
    state_pub.publish(machine.state.value)

    def on_event(msg: String) -> None:
        event = parse_event(msg.data)
        if event is None:
            rospy.logwarn_throttle(5.0, f"fsm: unknown event {msg.data!r} ignored")
            return
        before = machine.state
        if machine.handle(event):
            rospy.loginfo(f"fsm: {before.value} -{event.value}-> {machine.state.value}")
            state_pub.publish(machine.state.value)
        else:
            rospy.logdebug(f"fsm: {event.value} ignored in {before.value}")

    rospy.Subscriber("event", String, on_event, queue_size=100)
    rospy.loginfo(
        f"fsm: started in {machine.state.value} (reaching={cfg.reaching}, keep_reaching={cfg.keep_reaching})"
    )
    rospy.spin()
