"""The ``object_extractor`` node: colour, depth, /2d_kps and /hand_plane (time-synchronised) ->
/hand_pose (PoseStamped, camera frame, z = palm normal) and /object_depth_img (32FC1 metres,
0 off the object) (SPEC 2, 4)."""

from __future__ import annotations

import message_filters
import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from sensor_msgs.msg import Image

from handover.msg import Keypoints2D
from handover.perception import PerceptionError
from handover.perception.segment import extract, make_segmenter
from handover.ros.convert import EncodingError, depth_to_image, image_to_depth_m, image_to_rgb, matrix_to_pose
from handover.ros.params import load_config
from handover.ros.perception_glue import CAMERA_INFO, DEPTH, CameraInfoCache, colour_topic, warn

NAME = "object_extractor"


def main() -> None:
    rospy.init_node(NAME)
    cfg = load_config().perception
    segmenter = make_segmenter(cfg.segment)
    camera = CameraInfoCache()
    pose_pub = rospy.Publisher("/hand_pose", PoseStamped, queue_size=1)
    depth_pub = rospy.Publisher("/object_depth_img", Image, queue_size=1)

    def on_frame(rgb_msg: Image, depth_msg: Image, kps: Keypoints2D, plane: Vector3Stamped) -> None:
        if camera.intr is None:
            warn(NAME, f"no camera_info on {CAMERA_INFO} yet; frame skipped")
            return
        try:
            rgb, depth = image_to_rgb(rgb_msg), image_to_depth_m(depth_msg)
            if len(kps.x) != len(kps.y):
                raise PerceptionError(f"/2d_kps has {len(kps.x)} x and {len(kps.y)} y")
            keypoints = np.column_stack((kps.x, kps.y)).astype(float)
            normal = np.array((plane.vector.x, plane.vector.y, plane.vector.z))
            result = extract(rgb, depth, keypoints, normal, camera.intr, cfg, segmenter)
        except (EncodingError, PerceptionError) as exc:
            warn(NAME, str(exc))
            return
        pose = PoseStamped(header=depth_msg.header, pose=matrix_to_pose(result.hand_pose))
        pose_pub.publish(pose)
        depth_pub.publish(depth_to_image(result.object_depth, depth_msg.header))

    queue = cfg.extractor.topic_queue
    subs = [
        message_filters.Subscriber(colour_topic(), Image, queue_size=queue, buff_size=2**24),
        message_filters.Subscriber(DEPTH, Image, queue_size=queue, buff_size=2**24),
        message_filters.Subscriber("/2d_kps", Keypoints2D, queue_size=queue),
        message_filters.Subscriber("/hand_plane", Vector3Stamped, queue_size=queue),
    ]
    sync = message_filters.ApproximateTimeSynchronizer(subs, cfg.extractor.sync_queue, cfg.extractor.sync_slop)
    sync.registerCallback(on_frame)
    rospy.spin()

