"""The ``static_frames`` node: the lab's half of the static frames (SPEC 7) on tf_static, latched.

Two publishers own the frames on the real set-up: the lab launch publishes panda_link0 ->
marker_table -> camera_link (this node, for a live camera), the RealSense driver camera_link ->
its optical frames. A generated bag carries both, so the graph on a bag does not start this node.
"""

from __future__ import annotations

import rospy
import tf2_ros

from handover.ros.convert import lab_transforms
from handover.ros.entry import spin
from handover.ros.params import load_config

NAME = "static_frames"


class StaticFramesNode:
    def __init__(self) -> None:
        self.broadcaster = tf2_ros.StaticTransformBroadcaster()
        self.broadcaster.sendTransform(lab_transforms(load_config(), rospy.Time(0)))


def main() -> None:
    rospy.init_node(NAME)
    StaticFramesNode()
    spin()
