"""The ``object_extractor`` node: depth, 2d_kps, hand_plane and, for a segmenter that uses
colour (yolo), the colour image (time-synchronised) -> hand_pose (PoseStamped, camera frame,
z = palm normal) and object_depth_img (the depth masked to the object, 0 elsewhere, in the
camera's depth encoding: 16UC1 millimetres from the RealSense) (SPEC 2, 4).

At 30 Hz every image a node receives costs it CPU and latency on 2 shared cores, so the
default depth segmenter's node does not take the colour image, and the masked depth goes out
in millimetres (half the bytes of 32FC1, and lossless).
"""

from __future__ import annotations

import message_filters
import rospy
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from sensor_msgs.msg import Image

from handover.msg import Keypoints2D
from handover.perception import PerceptionError
from handover.perception.segment import extract, make_segmenter
from handover.ros import topics, validate
from handover.ros.convert import InputError, depth_to_image_like, matrix_to_pose
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.perception_io import CameraInfoCache, FrameWatch, colour_topic

NAME = "object_extractor"


class ObjectExtractorNode:
    def __init__(self) -> None:
        config = load_config()
        self.cfg = cfg = config.perception
        self.inputs = config.inputs
        self.health = health = NodeHealth(NAME, config.liveness)
        self.segmenter = make_segmenter(cfg.segment)
        self.camera = CameraInfoCache(health, config.inputs)
        self.pose_pub = health.publisher(topics.HAND_POSE, PoseStamped, queue_size=1)
        self.depth_pub = health.publisher(topics.OBJECT_DEPTH, Image, queue_size=1)
        queue = cfg.extractor.topic_queue
        subs = [
            message_filters.Subscriber(topics.DEPTH, Image, queue_size=queue, buff_size=2**24),
            message_filters.Subscriber(topics.KEYPOINTS, Keypoints2D, queue_size=queue),
            message_filters.Subscriber(topics.HAND_PLANE, Vector3Stamped, queue_size=queue),
        ]
        if self.segmenter.uses_colour:
            subs.append(message_filters.Subscriber(colour_topic(), Image, queue_size=queue, buff_size=2**24))
        self.names = [s.sub.resolved_name for s in subs]
        sync = message_filters.ApproximateTimeSynchronizer(subs, cfg.extractor.sync_queue, cfg.extractor.sync_slop)
        health.synchronise(sync, self.on_frame, subs)
        health.observe(subs[0], FrameWatch(NAME, subs[0].sub.resolved_name, cfg.no_frame_warn).seen)

    def on_frame(self, depth_msg: Image, kps: Keypoints2D, plane: Vector3Stamped, rgb_msg: Image | None = None) -> None:
        depth_topic, kps_topic, plane_topic, *colour_topic = self.names
        if self.camera.intr is None:
            self.health.refuse(depth_topic, f"no camera_info on {self.camera.topic} yet")
            return
        checks = [
            (depth_topic, lambda: validate.depth(depth_msg, self.inputs)),
            (kps_topic, lambda: validate.keypoints(kps.x, kps.y)),
            (plane_topic, lambda: validate.direction(plane.vector, self.inputs)),
            *((t, lambda: validate.rgb(rgb_msg, self.inputs)) for t in colour_topic),
        ]
        values = []
        for topic, check in checks:
            try:
                values.append(check())
            except InputError as exc:
                self.health.refuse(topic, str(exc))
                return
        depth, keypoints, normal, *colour = values
        rgb = colour[0] if colour else None
        try:
            result = extract(rgb, depth, keypoints, normal, self.camera.intr, self.cfg, self.segmenter)
        except PerceptionError as exc:
            self.health.refuse(depth_topic, str(exc))
            return
        pose = PoseStamped(header=depth_msg.header, pose=matrix_to_pose(result.hand_pose))
        self.pose_pub.publish(pose)
        self.depth_pub.publish(depth_to_image_like(result.object_depth, depth_msg))


def main() -> None:
    rospy.init_node(NAME)
    ObjectExtractorNode()
    spin()
