"""The ``mediapipe`` node: colour image -> /2d_kps, /hand_plane, hand_seen / hand_lost (SPEC 2, 4).

/hand_plane is a geometry_msgs/Vector3Stamped in the image's (camera optical) frame: the palm
normal averaged over the last frames, unit length, pointing from the palm towards the camera.
"""

from __future__ import annotations

import numpy as np
import rospy
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Image

from handover.msg import Keypoints2D
from handover.perception.hands import HandPresence, MediaPipeHandDetector, PalmNormalAverage, palm_normal
from handover.ros.convert import EncodingError, image_to_rgb
from handover.ros.params import load_config
from handover.ros.perception_glue import EventPublisher, StateListener, colour_topic, warn

NAME = "mediapipe"


def main() -> None:
    rospy.init_node(NAME)
    cfg = load_config().perception.hands
    detector = MediaPipeHandDetector(cfg)
    rospy.on_shutdown(detector.close)
    presence = HandPresence(cfg.lost_frames)
    average = PalmNormalAverage(cfg.normal_window)
    state = StateListener(presence.state_changed)
    send = EventPublisher()
    kps_pub = rospy.Publisher("/2d_kps", Keypoints2D, queue_size=1)
    plane_pub = rospy.Publisher("/hand_plane", Vector3Stamped, queue_size=1)

    def on_image(msg: Image) -> None:
        try:
            rgb = image_to_rgb(msg)
        except EncodingError as exc:
            warn(NAME, str(exc))
            return
        hand = detector.detect(rgb, msg.header.stamp.to_sec())
        event = presence.update(hand is not None, state.state)
        if event is not None:
            send(event)
        if hand is None:
            if presence.misses >= cfg.lost_frames:
                average.reset()
            return
        pixels = np.clip(np.round(hand.keypoints), -32768, 32767).astype(np.int16)
        kps_pub.publish(Keypoints2D(header=msg.header, x=pixels[:, 0].tolist(), y=pixels[:, 1].tolist()))
        normal = average.add(palm_normal(hand.world, cfg.palm_landmarks))
        plane = Vector3Stamped(header=msg.header)
        plane.vector.x, plane.vector.y, plane.vector.z = (float(c) for c in normal)
        plane_pub.publish(plane)

    topic = colour_topic()
    rospy.Subscriber(topic, Image, on_image, queue_size=1, buff_size=2**24)
    rospy.loginfo(f"{NAME}: hands from {topic}")
    rospy.spin()
