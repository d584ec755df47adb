"""The ``perception_overlay`` node: what perception made of each colour frame, drawn on it
(handover.perception.overlay), as ``perception_overlay`` (sensor_msgs/Image, rgb8) for rviz.

It reads the colour image perception reads (the projected one with ``~occlusion``), 2d_kps,
hand_pose, object_depth_img, 3d_object_bb and pose_target (panda_link0, through tf2), and
draws each frame with the latest of each that is at most ``perception.hands.lost_after`` older
than the frame (older: perception has lost it). It subscribes to its inputs (and to tf) only
while someone subscribes to the overlay, so it costs nothing otherwise.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Image

from handover.msg import BoundingBox3DStamped, Keypoints2D
from handover.perception.overlay import Perceived, draw
from handover.ros import topics, validate
from handover.ros.convert import rgb_to_image, transform_to_matrix
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.perception_io import CameraInfoCache, colour_topic

NAME = "perception_overlay"


class PerceptionOverlayNode(rospy.SubscribeListener):
    def __init__(self) -> None:
        super().__init__()
        cfg = load_config()
        self.inputs, self.base, self.camera_frame = cfg.inputs, cfg.frames.base, cfg.frames.camera
        self.max_age = cfg.perception.hands.lost_after
        self.health = NodeHealth(NAME, cfg.liveness)
        self.lock = threading.Lock()
        self.latest: dict[str, tuple[float, Any]] = {}  # part -> (stamp [s], value)
        self.subs: list[rospy.Subscriber] = []
        self.camera: CameraInfoCache | None = None
        self.tf = tf2_ros.Buffer()
        self.listener: tf2_ros.TransformListener | None = None
        self.pub = self.health.publisher(topics.OVERLAY, Image, queue_size=1, subscriber_listener=self)

    # -- subscribed only while the overlay is --------------------------------------------------
    def peer_subscribe(self, topic_name: str, topic_publish: Callable, peer_publish: Callable) -> None:
        with self.lock:
            if self.subs:
                return
            self.camera = self.camera or CameraInfoCache(self.health, self.inputs)
            self.listener = tf2_ros.TransformListener(self.tf)
            inputs = (
                (topics.KEYPOINTS, Keypoints2D, self.on_keypoints),
                (topics.HAND_POSE, PoseStamped, self.on_hand),
                (topics.OBJECT_DEPTH, Image, self.on_mask),
                (topics.BOX, BoundingBox3DStamped, self.on_box),
                (topics.TARGET, PoseStamped, self.on_target),
                (colour_topic(), Image, self.on_colour),
            )
            self.subs = [self.health.subscribe(t, k, cb, queue_size=1, buff_size=2**24) for t, k, cb in inputs]

    def peer_unsubscribe(self, topic_name: str, num_peers: int) -> None:
        with self.lock:
            if num_peers == 0:
                for sub in self.subs:
                    sub.unregister()
                if self.listener is not None:
                    self.listener.unregister()
                self.subs, self.latest, self.listener = [], {}, None

    # -- inputs --------------------------------------------------------------------------------
    def keep(self, part: str, header, read: Callable[[], Any]) -> None:
        """Keep the latest ``part``; an InputError of ``read`` is the guard's refusal."""
        value = read()
        with self.lock:
            self.latest[part] = (header.stamp.to_sec(), value)

    def on_keypoints(self, msg: Keypoints2D) -> None:
        self.keep("keypoints", msg.header, lambda: validate.keypoints(msg.x, msg.y))

    def on_hand(self, msg: PoseStamped) -> None:
        self.keep("palm", msg.header, lambda: validate.pose(msg.pose, self.inputs))

    def on_mask(self, msg: Image) -> None:
        self.keep("mask", msg.header, lambda: validate.depth(msg, self.inputs) > 0)

    def on_box(self, msg: BoundingBox3DStamped) -> None:
        self.keep(
            "box", msg.header, lambda: (validate.pose(msg.center, self.inputs), validate.size(msg.size, self.inputs))
        )

    def on_target(self, msg: PoseStamped) -> None:
        self.keep("target", msg.header, lambda: validate.pose(msg.pose, self.inputs)[:3, 3])

    def on_colour(self, msg: Image) -> None:
        if self.camera is None or self.camera.intr is None:
            return
        rgb = validate.rgb(msg, self.inputs)
        now = msg.header.stamp.to_sec()
        with self.lock:
            fresh = {k: v for k, (t, v) in self.latest.items() if abs(now - t) <= self.max_age}
        box_pose, box_size = fresh.get("box", (None, None))
        seen = Perceived(
            keypoints=fresh.get("keypoints"),
            palm=fresh.get("palm"),
            mask=fresh.get("mask"),
            box_pose=box_pose,
            box_size=box_size,
            target=self.in_camera(fresh.get("target")),
        )
        self.pub.publish(rgb_to_image(draw(rgb, self.camera.intr, seen), msg.header))

    def in_camera(self, position: np.ndarray | None) -> np.ndarray | None:
        """A panda_link0 position in the camera frame; None without one or a transform."""
        if position is None:
            return None
        try:
            tf = self.tf.lookup_transform(self.camera_frame, self.base, rospy.Time(0))
        except tf2_ros.TransformException as exc:
            self.health.warn(f"target not drawn: {exc}")
            return None
        camera_from_base = transform_to_matrix(tf.transform)
        return camera_from_base[:3, :3] @ position + camera_from_base[:3, 3]


def main() -> None:
    rospy.init_node(NAME)
    PerceptionOverlayNode()
    spin()
