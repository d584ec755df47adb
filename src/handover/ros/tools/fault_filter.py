"""The ``fault_filter`` node: the camera topics replayed with injected faults (handover.faults).

Reads colour, aligned depth and camera_info under ``faults_in/`` (a bag played with its topics
remapped there) paired by exact stamp, passes every frame through the FaultInjector and
publishes what comes out on the topics the graph reads. ``faults_in/tf_static`` is republished
on ``tf_static``; while a TF fault is configured the camera_link transform goes out on ``tf``
with every frame instead (jumped or missing during the fault). The faults (``faults.active``)
start when ``state`` first becomes ``faults.onset_state``. Test-only: not in reactive.launch.
"""

from __future__ import annotations

import argparse
import copy

import message_filters
import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from handover.faults import FaultInjector, Frame
from handover.ros import topics
from handover.ros.convert import EncodingError, depth_to_image, image_to_depth_m, image_to_rgb, rgb_to_image
from handover.ros.entry import spin
from handover.ros.params import load_config

NAME = "fault_filter"


def scaled_info(msg: CameraInfo, scale: float) -> CameraInfo:
    """camera_info of an image ``scale`` times the size (the images themselves unchanged)."""
    out = copy.deepcopy(msg)
    out.width, out.height = round(msg.width * scale), round(msg.height * scale)
    out.K = [k * scale if i in (0, 2, 4, 5) else k for i, k in enumerate(msg.K)]
    out.P = [p * scale if i in (0, 2, 5, 6) else p for i, p in enumerate(msg.P)]
    return out


class FaultFilterNode:
    def __init__(self) -> None:
        self.cfg = load_config()
        self.injector = FaultInjector(self.cfg.faults)
        self.camera_link = self.cfg.frames.camera_link
        self.camera_edge = None  # the camera_link TransformStamped, sent per frame under TF faults
        self.colour_pub = rospy.Publisher(topics.COLOUR, Image, queue_size=30)
        self.depth_pub = rospy.Publisher(topics.DEPTH, Image, queue_size=30)
        self.info_pub = rospy.Publisher(topics.DEPTH_INFO, CameraInfo, queue_size=30)
        self.tf_pub = rospy.Publisher(topics.TF, TFMessage, queue_size=30)
        self.static_pub = rospy.Publisher(topics.TF_STATIC, TFMessage, queue_size=5, latch=True)
        rospy.Subscriber(f"{topics.FAULTS_IN}/{topics.TF_STATIC}", TFMessage, self.on_static, queue_size=5)
        rospy.Subscriber(topics.STATE, String, self.on_state, queue_size=10)
        subs = [
            message_filters.Subscriber(f"{topics.FAULTS_IN}/{topics.COLOUR}", Image, queue_size=30, buff_size=2**24),
            message_filters.Subscriber(f"{topics.FAULTS_IN}/{topics.DEPTH}", Image, queue_size=30, buff_size=2**24),
            message_filters.Subscriber(f"{topics.FAULTS_IN}/{topics.DEPTH_INFO}", CameraInfo, queue_size=30),
        ]
        message_filters.TimeSynchronizer(subs, 30).registerCallback(self.on_frame)
        rospy.loginfo(
            "fault_filter: injecting %s from %s",
            list(self.injector.active) or "nothing",
            self.cfg.faults.onset_state or "the first frame",
        )

    def on_state(self, msg: String) -> None:
        if self.cfg.faults.onset_state and msg.data.strip() == self.cfg.faults.onset_state:
            self.injector.begin(rospy.get_time())

    def on_static(self, msg: TFMessage) -> None:
        if not self.injector.tf_faults:
            self.static_pub.publish(msg)
            return
        keep = [t for t in msg.transforms if t.child_frame_id.lstrip("/") != self.camera_link]
        self.camera_edge = next((t for t in msg.transforms if t.child_frame_id.lstrip("/") == self.camera_link), None)
        self.static_pub.publish(TFMessage(transforms=keep))

    def on_frame(self, colour: Image, depth: Image, info: CameraInfo) -> None:
        try:
            frame = Frame(colour.header.stamp.to_sec(), image_to_rgb(colour), image_to_depth_m(depth))
        except EncodingError as err:
            rospy.logwarn_throttle(5.0, "fault_filter: input frame not usable: %s", err)
            return
        for out in self.injector.push(frame):
            self.publish(out, colour.header, info)

    def publish(self, f: Frame, header, info: CameraInfo) -> None:
        header = copy.deepcopy(header)
        header.stamp = rospy.Time.from_sec(f.stamp)
        if self.injector.tf_faults and self.camera_edge is not None and f.tf:
            edge = copy.deepcopy(self.camera_edge)
            edge.header.stamp = header.stamp
            t = edge.transform.translation
            t.x, t.y, t.z = np.add((t.x, t.y, t.z), f.camera_offset).tolist()
            self.tf_pub.publish(TFMessage(transforms=[edge]))
        colour = rgb_to_image(f.rgb, header)
        colour.encoding = f.colour_encoding
        depth = depth_to_image(f.depth, header)
        depth.encoding = f.depth_encoding
        info = scaled_info(info, f.info_scale) if f.info_scale != 1.0 else copy.deepcopy(info)
        info.header = header
        self.info_pub.publish(info)
        self.depth_pub.publish(depth)
        self.colour_pub.publish(colour)


def main() -> None:
    argparse.ArgumentParser(  # no options: --help describes the node
        prog=NAME, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args(rospy.myargv()[1:])
    rospy.init_node(NAME)
    FaultFilterNode()
    spin()
