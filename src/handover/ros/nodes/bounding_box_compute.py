"""The ``bounding_box_compute`` node: hand_pose + object_depth_img -> 3d_object_bb and rviz
markers (SPEC 2, 4).

Every synchronised frame updates the box score. A frame whose mask holds too few object points
still publishes a box, with size 0 and its (collapsed) score as probability, centred on the
hand: that is how pose_planner learns the object is gone (object_lost) without guessing from
silence; a size-0 box is never a target.
"""

from __future__ import annotations

import message_filters
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from handover.msg import BoundingBox3DStamped
from handover.perception import PerceptionError
from handover.perception.box import BoxScore, object_points, oriented_box
from handover.ros import topics, validate
from handover.ros.convert import InputError, box_markers, matrix_to_pose
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.perception_io import CameraInfoCache

NAME = "bounding_box_compute"


class BoundingBoxComputeNode:
    def __init__(self) -> None:
        config = load_config()
        self.cfg = cfg = config.perception
        self.inputs = config.inputs
        self.health = health = NodeHealth(NAME, config.liveness)
        self.camera = CameraInfoCache(health, config.inputs)
        self.score = BoxScore(cfg.box)
        self.box_pub = health.publisher(topics.BOX, BoundingBox3DStamped, queue_size=1)
        self.marker_pub = health.publisher(topics.MARKERS, MarkerArray, queue_size=1)
        queue = cfg.extractor.topic_queue
        subs = [
            message_filters.Subscriber(topics.HAND_POSE, PoseStamped, queue_size=queue),
            message_filters.Subscriber(topics.OBJECT_DEPTH, Image, queue_size=queue, buff_size=2**24),
        ]
        self.hand_topic, self.depth_topic = (s.sub.resolved_name for s in subs)
        health.synchronise(message_filters.TimeSynchronizer(subs, cfg.extractor.sync_queue), self.on_frame, subs)

    def on_frame(self, hand: PoseStamped, depth_msg: Image) -> None:
        if self.camera.intr is None:
            self.health.refuse(self.depth_topic, f"no camera_info on {self.camera.topic} yet")
            return
        try:
            validate.frame_id(hand.header.frame_id)
            hand_pose = validate.pose(hand.pose, self.inputs)
        except InputError as exc:
            self.health.refuse(self.hand_topic, str(exc))
            return
        try:
            depth = validate.depth(depth_msg, self.inputs)
        except InputError as exc:
            self.health.refuse(self.depth_topic, str(exc))
            return
        msg = BoundingBox3DStamped(header=hand.header)
        try:
            points = object_points(depth, self.camera.intr, hand_pose, self.cfg.extractor.cube_delta)
            box = oriented_box(points, hand_pose, self.cfg.box)
        except PerceptionError as exc:
            self.health.warn(f"no box: {exc}")
            msg.probability = self.score.update(0.0, None, hand.header.stamp.to_sec())
            msg.center = matrix_to_pose(hand_pose)
            self.box_pub.publish(msg)
            return
        msg.probability = self.score.update(box.volume, box.centre, hand.header.stamp.to_sec())
        msg.center = matrix_to_pose(box.pose)
        msg.size.x, msg.size.y, msg.size.z = (float(s) for s in box.size)
        self.box_pub.publish(msg)
        self.marker_pub.publish(box_markers(hand.header, box.pose, box.size, hand_pose))


def main() -> None:
    rospy.init_node(NAME)
    BoundingBoxComputeNode()
    spin()
