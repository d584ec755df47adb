"""The ``mediapipe`` node: colour image (+ aligned depth) -> 2d_kps, hand_plane, hand_seen /
hand_lost (SPEC 2, 4).

Only an offered palm counts (handover.perception.tracker.HandTracker): the back of a hand, a
fist, a pointing hand or a palm turned away is no hand, with one throttled line saying why,
and nothing goes out for it. hand_plane is a geometry_msgs/Vector3Stamped in the image's
(camera optical) frame: the palm normal averaged over the last ``normal_window`` s, unit
length, pointing out of the palm (towards the camera). With ``hands.normal_source: fused``
(default) each frame's world-landmark normal is refined by the depth plane of the palm pixels
(handover.perception.segment.hand_plane_normal); the aligned depth, paired with the colour by
message_filters, also refuses frames whose keypoints read two surfaces (the depth lagging the
colour); a frame whose depth is unusable keeps the world-landmark normal.

Every detected hand, offered or not, whose keypoints the depth places also goes out as the
person's geometry (``person_geometry``, handover.perception.person: the keypoints lifted with the
depth as spheres, the forearm's where the depth shows it beyond the wrist, the palm and its
velocity, in the image's frame) for the separation monitor and rviz.
"""

from __future__ import annotations

import message_filters
import numpy as np
import rospy
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Image

from handover.msg import Keypoints2D, PersonGeometry
from handover.perception import PerceptionError
from handover.perception.hands import MediaPipeHandDetector
from handover.perception.person import PersonSensor
from handover.perception.tracker import HandTracker
from handover.ros import topics, validate
from handover.ros.convert import InputError, person_to_msg
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.perception_io import CameraInfoCache, EventPublisher, FrameWatch, StateListener, colour_topic

NAME = "mediapipe"


class MediaPipeNode:
    def __init__(self) -> None:
        config = load_config()
        perception = config.perception
        cfg = perception.hands
        self.inputs = config.inputs
        self.health = health = NodeHealth(NAME, config.liveness)
        self.detector = MediaPipeHandDetector(cfg)
        rospy.on_shutdown(self.detector.close)
        self.detector.warm_up()
        self.tracker = HandTracker(perception)
        self.state = StateListener(health, self.tracker.state_changed)
        self.camera = CameraInfoCache(health, config.inputs)
        self.send = EventPublisher(health)
        self.kps_pub = health.publisher(topics.KEYPOINTS, Keypoints2D, queue_size=1)
        self.plane_pub = health.publisher(topics.HAND_PLANE, Vector3Stamped, queue_size=1)
        self.person = PersonSensor(perception.extractor, config.safety.person)
        self.person_pub = health.publisher(topics.PERSON, PersonGeometry, queue_size=1)
        ex = perception.extractor
        subs = [
            message_filters.Subscriber(t, Image, queue_size=ex.topic_queue, buff_size=2**24)
            for t in (colour_topic(), topics.DEPTH)
        ]
        self.colour, self.depth = (s.sub.resolved_name for s in subs)
        sync = message_filters.ApproximateTimeSynchronizer(subs, ex.sync_queue, ex.sync_slop)
        health.synchronise(sync, self.on_image, subs)
        rospy.loginfo(f"{NAME}: hands from {self.colour}, palm depth from {self.depth}")
        for sub in subs:
            health.observe(sub, FrameWatch(NAME, sub.sub.resolved_name, perception.no_frame_warn).seen)

    def on_image(self, msg: Image, depth_msg: Image) -> None:
        try:
            rgb = validate.rgb(msg, self.inputs)
        except InputError as exc:
            self.health.refuse(self.colour, str(exc))
            return
        try:
            depth = validate.depth(depth_msg, self.inputs)
        except InputError as exc:
            self.health.warn(f"{self.depth} not usable ({exc}): palm normal from the world landmarks only")
            depth = None
        try:
            hand = self.detector.detect(rgb, msg.header.stamp.to_sec())
        except PerceptionError as exc:
            self.health.refuse(self.colour, str(exc))
            return
        stamp = msg.header.stamp.to_sec()
        person = self.person.update(hand, depth, self.camera.intr, msg.header.frame_id, stamp)
        if person is not None:
            self.person_pub.publish(person_to_msg(person, msg.header))
        out = self.tracker.update(hand, depth, self.camera.intr, self.state.state, stamp)
        if out.event is not None:
            self.send(out.event)
        if out.refusal is not None:
            self.health.refuse(self.colour, out.refusal)
        if out.normal is None:
            return
        normal = out.normal
        plane = Vector3Stamped(header=msg.header)
        plane.vector.x, plane.vector.y, plane.vector.z = (float(c) for c in normal)
        pixels = np.clip(np.round(hand.keypoints), -32768, 32767).astype(np.int16)
        # both at once: object_extractor needs the pair, and keypoints sent before the palm
        # plane's fit would only wait in its synchroniser
        self.kps_pub.publish(Keypoints2D(header=msg.header, x=pixels[:, 0].tolist(), y=pixels[:, 1].tolist()))
        self.plane_pub.publish(plane)


def main() -> None:
    rospy.init_node(NAME)
    MediaPipeNode()
    spin()
