"""Seeded malformed messages for every input topic of the graph (the hostile-input test).

:func:`storm` yields volleys: one malformed message with the valid companions a synchroniser
needs to hand it to the node's callback (the same stamp on depth, keypoints and palm plane for
object_extractor, on colour and depth for mediapipe, on /hand_pose and /object_depth_img for
bounding_box_compute). The companions' depth reads nothing (a covered lens): valid, but with
no hand or object in it, so the storm never starts a handover itself. Every malformed message
serialises (an attacker or a broken driver can put it on the wire), and none is a valid command
in disguise: no event a node would act on, no finite target in range, no joint state a node may
take for the arm's, no person geometry near the arm. ``kind`` says what is wrong with it, for the table.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, TransformStamped, Vector3Stamped
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header, String
from tf2_msgs.msg import TFMessage

from handover.config import Config
from handover.fsm import parse_event
from handover.motion.robot import ARM_JOINTS
from handover.msg import BoundingBox3DStamped, Keypoints2D, PoseStampedTyped
from handover.msg import PersonGeometry as PersonGeometryMsg
from handover.ros import topics
from handover.ros.convert import camera_info, depth_to_image, matrix_to_pose, person_to_msg, rgb_to_image
from handover.safety.person import PersonGeometry
from handover.scene import Scene
from handover.scene.scene import camera_in_base

COLOUR, DEPTH, INFO = topics.COLOUR, topics.DEPTH, topics.DEPTH_INFO
TYPES = {
    COLOUR: Image,
    DEPTH: Image,
    INFO: CameraInfo,
    topics.JOINT_STATES: JointState,
    topics.TF: TFMessage,
    topics.EVENT: String,
    topics.KEYPOINTS: Keypoints2D,
    topics.HAND_PLANE: Vector3Stamped,
    topics.HAND_POSE: PoseStamped,
    topics.OBJECT_DEPTH: Image,
    topics.BOX: BoundingBox3DStamped,
    topics.TARGET_TYPED: PoseStampedTyped,
    topics.JOINT_POSES: PoseArray,
    topics.PERSON: PersonGeometryMsg,
}
TOPICS = tuple(TYPES)
NAN, INF = float("nan"), float("inf")


@dataclass(frozen=True)
class Shot:
    """One message of a volley; ``kind`` is empty for a valid companion."""

    topic: str
    msg: Any
    kind: str


@dataclass(frozen=True)
class Base:
    """One valid camera frame the malformed messages are cut from (camera optical frame)."""

    rgb: np.ndarray  # HxWx3 uint8
    depth: np.ndarray  # HxW uint16 millimetres
    info: CameraInfo
    keypoints: np.ndarray  # (21, 2) px
    normal: np.ndarray  # unit palm normal
    hand: np.ndarray  # 4x4 hand pose
    camera_frame: str
    base_frame: str


def scene_base(config: Config, frame: int = 0) -> Base:
    """A Base from a generated scene frame (trajectory N, the jenga block resting, seed 1)."""
    scene = Scene(config, "N", "jenga", "rest15", seed=1)
    rgb, depth, gt = scene.frame(frame)
    camera_from_base = np.linalg.inv(camera_in_base(config))
    hand = camera_from_base @ gt.hand_in_base
    return Base(
        rgb,
        depth,
        camera_info(scene.intrinsics),
        np.asarray(gt.keypoints_px, dtype=float),
        hand[:3, 2],
        hand,
        config.frames.camera,
        config.frames.base,
    )


def storm(base: Base, count: int, seed: int, now: Callable[[], rospy.Time]) -> Iterator[list[Shot]]:
    """Volleys holding ``count`` malformed messages in all, the topics in a seeded order
    (every topic once per round); ``now`` stamps each volley."""
    rng = np.random.default_rng(seed)
    sent = 0
    while True:
        for topic in rng.permutation(TOPICS):
            if sent >= count:
                return
            volley = _VOLLEYS[str(topic)](base, rng, now())
            sent += sum(1 for shot in volley if shot.kind)
            yield volley


def _stamped(msg: Any, stamp: rospy.Time, frame: str) -> Any:
    msg.header.stamp, msg.header.frame_id = stamp, frame
    return msg


def _bad_image(msg: Image, rng: np.random.Generator) -> str:
    """Break ``msg`` (an 8x8 crop) in place; what is wrong with it."""
    choice = int(rng.integers(8))
    if choice == 0:
        msg.height, msg.data = 0, b""
        return "height 0"
    if choice == 1:
        msg.width, msg.data = 0, b""
        return "width 0"
    if choice == 2:
        msg.step = 1
        return "step below a row"
    if choice == 3:
        msg.data = msg.data[: len(msg.data) // 3]
        return "data shorter than step x height"
    if choice == 4:
        msg.encoding = str(rng.choice(["yuv422", "", "rgba16", "\u00e9t\u00e9", "8UC3" * 50]))
        return "unknown encoding"
    if choice == 5:
        msg.width, msg.height, msg.step = 100000, 100000, 300000
        return "100000x100000 with 200 bytes"
    if choice == 6:
        msg.width = msg.height = 2**32 - 1
        return "size 2^32-1"
    msg.step, msg.data = 2**32 - 1, b"\x00" * 16
    return "step 2^32-1"


def _colour(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    bad = rgb_to_image(base.rgb[:8, :8])
    kind = _bad_image(bad, rng)
    cam = base.camera_frame
    return [
        Shot(DEPTH, _stamped(_blank(base), stamp, cam), ""),
        Shot(COLOUR, _stamped(bad, stamp, cam), kind),
    ]


def _depth(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    bad = depth_to_image(base.depth[:8, :8])
    kind = _bad_image(bad, rng)
    cam = base.camera_frame
    return [
        Shot(topics.KEYPOINTS, _stamped(_keypoints(base.keypoints), stamp, cam), ""),
        Shot(topics.HAND_PLANE, _stamped(_vector(base.normal), stamp, cam), ""),
        Shot(DEPTH, _stamped(bad, stamp, cam), kind),
    ]


def _object_depth(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    bad = depth_to_image(base.depth[:8, :8])
    kind = _bad_image(bad, rng)
    cam = base.camera_frame
    hand = PoseStamped(pose=matrix_to_pose(base.hand))
    return [
        Shot(topics.HAND_POSE, _stamped(hand, stamp, cam), ""),
        Shot(topics.OBJECT_DEPTH, _stamped(bad, stamp, cam), kind),
    ]


def _info(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    msg = copy.deepcopy(base.info)
    k = list(msg.K)
    choice = int(rng.integers(7))
    if choice == 0:
        k[0] = k[4] = float(rng.choice([1e7, 1e12, 1e300]))
        kind = "huge focal length"
    elif choice == 1:
        k[0] = float(rng.choice([0.0, -615.0, 1e-9]))
        kind = "focal length 0 or negative"
    elif choice == 2:
        k[int(rng.integers(9))] = float(rng.choice([NAN, INF, -INF]))
        kind = "K not finite"
    elif choice == 3:
        k[2] = float(rng.choice([-1e6, 1e6, 1e300]))
        kind = "principal point outside the image"
    elif choice == 4:
        msg.width, kind = 0, "width 0"
    elif choice == 5:
        msg.height, kind = 0, "height 0"
    else:
        msg.width = msg.height = 2**32 - 1
        kind = "size 2^32-1"
    msg.K = k
    return [Shot(INFO, _stamped(msg, stamp, base.camera_frame), kind)]


def _joint_state(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    names = list(ARM_JOINTS)
    q, v = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], [0.0] * 7
    choice = int(rng.integers(8))
    if choice == 0:
        q[int(rng.integers(7))], kind = NAN, "NaN position"
    elif choice == 1:
        v[int(rng.integers(7))], kind = float(rng.choice([1e6, 1e300, -1e9])), "absurd velocity"
    elif choice == 2:
        v[0], kind = INF, "infinite velocity"
    elif choice == 3:
        q, kind = q[:4], "fewer positions than names"
    elif choice == 4:
        names, kind = names[:5], "arm joints missing"
    elif choice == 5:
        names, kind = [names[0]] * 7, "names repeated"
    elif choice == 6:
        q[3], kind = 1e12, "position 1e12 rad"
    else:
        stamp, kind = stamp + rospy.Duration(float(rng.choice([5.0, 1e6]))), "stamped in the future"
        q[0] = NAN  # never a state the arm could take for its own
    msg = JointState(name=names, position=q, velocity=v)
    msg.header.stamp = stamp
    return [Shot(topics.JOINT_STATES, msg, kind)]


def _tf(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    tf = TransformStamped()
    tf.header.stamp, tf.header.frame_id, tf.child_frame_id = stamp, "hostile_parent", "hostile_child"
    tf.transform.rotation.w = 1.0
    choice = int(rng.integers(6))
    if choice == 0:
        tf.transform.translation.x, kind = NAN, "NaN translation"
    elif choice == 1:
        tf.transform.rotation.w, kind = 0.0, "zero quaternion"
    elif choice == 2:
        tf.child_frame_id, kind = "", "empty child frame"
    elif choice == 3:
        tf.header.frame_id, kind = "", "empty parent frame"
    elif choice == 4:
        tf.child_frame_id, kind = tf.header.frame_id, "a frame its own parent"
    else:
        tf.transform.rotation.x, tf.transform.rotation.w, kind = INF, INF, "infinite quaternion"
    return [Shot(topics.TF, TFMessage(transforms=[tf]), kind)]


def _event(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    while True:
        choice = int(rng.integers(5))
        if choice == 0:
            text = ""
        elif choice == 1:
            text = "x" * int(rng.integers(1, 20000))
        elif choice == 2:
            text = "".join(chr(int(c)) for c in rng.integers(0x20, 0x2FFF, int(rng.integers(1, 40))))
        elif choice == 3:
            text = str(rng.choice(["START", "hand_seen; end", "Object_Seen", "end end"]))
        else:
            text = "\x00\n\t"
        if parse_event(text) is None:
            return [Shot(topics.EVENT, String(text), "not an event")]


def _keypoint_volley(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    if rng.random() < 0.3:
        bad, kind = Keypoints2D(x=[32767] * 21, y=[-32768] * 21), "keypoints far off the image"
    else:
        n = int(rng.choice([0, 5, 20, 22, 500]))
        bad, kind = Keypoints2D(x=list(range(n)), y=list(range(max(0, n - 1)))), "wrong number of keypoints"
    cam = base.camera_frame
    return [
        Shot(DEPTH, _stamped(_blank(base), stamp, cam), ""),
        Shot(topics.HAND_PLANE, _stamped(_vector(base.normal), stamp, cam), ""),
        Shot(topics.KEYPOINTS, _stamped(bad, stamp, cam), kind),
    ]


def _bad_vector(rng: np.random.Generator) -> tuple[np.ndarray, str]:
    return [
        (np.array([NAN, 0.0, 1.0]), "NaN"),
        (np.array([INF, -INF, 0.0]), "infinite"),
        (np.array([1e200, 0.0, 0.0]), "1e200"),
        (np.zeros(3), "zero"),
        (np.array([1e-300, 0.0, 0.0]), "1e-300"),
        (np.array([0.0, 0.0, 2.0]), "length 2"),
    ][int(rng.integers(6))]


def _plane_volley(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    vector, kind = _bad_vector(rng)
    cam = base.camera_frame
    return [
        Shot(DEPTH, _stamped(_blank(base), stamp, cam), ""),
        Shot(topics.KEYPOINTS, _stamped(_keypoints(base.keypoints), stamp, cam), ""),
        Shot(topics.HAND_PLANE, _stamped(_vector(vector), stamp, cam), kind),
    ]


def _bad_pose(m: np.ndarray, rng: np.random.Generator) -> tuple[Pose, str]:
    pose = matrix_to_pose(m)
    o, p = pose.orientation, pose.position
    choice = int(rng.integers(6))
    if choice == 0:
        o.x = o.y = o.z = o.w = 0.0
        return pose, "zero quaternion"
    if choice == 1:
        o.x, o.y, o.z, o.w = 0.0, 0.0, 3.0, 4.0
        return pose, "quaternion of norm 5"
    if choice == 2:
        o.y = NAN
        return pose, "NaN quaternion"
    if choice == 3:
        p.x = NAN
        return pose, "NaN position"
    if choice == 4:
        p.x = INF
        return pose, "infinite position"
    p.z = 1e200
    return pose, "position 1e200 m"


def _bad_frame(rng: np.random.Generator, good: str) -> tuple[str, str]:
    return [("", "empty frame_id"), ("/" + good, "frame_id starting with '/'")][int(rng.integers(2))]


def _hand_pose(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    cam = base.camera_frame
    if rng.random() < 0.25:
        pose, (frame, kind) = matrix_to_pose(base.hand), _bad_frame(rng, cam)
    else:
        (pose, kind), frame = _bad_pose(base.hand, rng), cam
    return [
        Shot(topics.OBJECT_DEPTH, _stamped(_blank(base), stamp, cam), ""),
        Shot(topics.HAND_POSE, _stamped(PoseStamped(pose=pose), stamp, frame), kind),
    ]


def _box(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    cam = base.camera_frame
    msg = BoundingBox3DStamped(center=matrix_to_pose(base.hand), probability=0.9)
    msg.size.x, msg.size.y, msg.size.z = 0.074, 0.025, 0.015
    frame = cam
    choice = int(rng.integers(5))
    if choice == 0:
        msg.center, kind = _bad_pose(base.hand, rng)
    elif choice == 1:
        msg.size.x, kind = float(rng.choice([NAN, INF, -0.05, 1e30])), "size not finite, negative or 1e30 m"
    elif choice == 2:
        msg.probability, kind = float(rng.choice([NAN, -1.0, 5.0, INF])), "probability outside 0..1"
    elif choice == 3:
        frame, kind = _bad_frame(rng, cam)
    else:
        stamp, kind = stamp + rospy.Duration(1e6), "stamped in the future"
        msg.center.orientation.w = 0.0  # never a box a node may take
        msg.center.orientation.x = msg.center.orientation.y = msg.center.orientation.z = 0.0
    return [Shot(topics.BOX, _stamped(msg, stamp, frame), kind)]


def _target(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    reach = np.eye(4)
    reach[:3, 3] = (0.5, 0.0, 0.3)
    pose, kind = _bad_pose(reach, rng)
    frame = base.base_frame
    if rng.random() < 0.25:
        frame, kind = _bad_frame(rng, frame)
        pose.position.z = 1e30  # out of reach and range however the frame is read
        kind += ", position 1e30 m"
    target = PoseStampedTyped(posestamped=_stamped(PoseStamped(pose=pose), stamp, frame), lateral=False)
    return [Shot(topics.TARGET_TYPED, target, kind)]


def _joint_poses(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    n = 11
    points = np.tile(base.hand[:3, 3], (n, 1))
    choice = int(rng.integers(5))
    if choice == 0:
        n, kind = int(rng.choice([0, 5, 100])), "wrong number of link origins"
    elif choice == 1:
        points[int(rng.integers(n))] = NAN
        kind = "NaN link origin"
    elif choice == 2:
        points[:, 2] = 1e200
        kind = "link origins 1e200 m away"
    elif choice == 3:
        stamp, kind = stamp + rospy.Duration(1e6), "stamped in the future"
    else:
        points[:, 2] = -1.0
        kind = "every link behind the camera"
    msg = PoseArray(poses=[Pose() for _ in range(n)])
    for pose, p in zip(msg.poses, np.resize(points, (n, 3)), strict=True):
        pose.position.x, pose.position.y, pose.position.z = (float(c) for c in p)
        pose.orientation.w = 1.0
    return [Shot(topics.JOINT_POSES, _stamped(msg, stamp, base.camera_frame), kind)]


def _person(base: Base, rng: np.random.Generator, stamp: rospy.Time) -> list[Shot]:
    msg = _spheres(base, rng, 90)  # a hand's spheres
    n = len(msg.radii)
    frame = base.camera_frame
    choice = int(rng.integers(10))
    if choice == 0:
        if rng.random() < 0.5:
            msg.centers, msg.radii, kind = [], [], "no sphere"
        else:
            msg.radii, kind = msg.radii[: int(rng.integers(n))], "fewer radii than centres"
    elif choice == 1:
        msg.radii[int(rng.integers(n))] = float(rng.choice([NAN, INF, 0.0, -0.02]))
        kind = "radius not finite, zero or negative"
    elif choice == 2:
        msg.radii[int(rng.integers(n))], kind = 1e30, "radius 1e30 m"  # float32 holds it
    elif choice == 3:
        centre = msg.centers[int(rng.integers(n))]
        setattr(centre, str(rng.choice(["x", "y", "z"])), float(rng.choice([NAN, INF, -INF])))
        kind = "centre not finite"
    elif choice == 4:
        msg.centers[int(rng.integers(n))].z, kind = 1e200, "a centre 1e200 m away"
    elif choice == 5:
        msg, kind = _spheres(base, rng, int(rng.choice([2000, 20000]))), "too many spheres"  # beyond inputs.max_spheres
    elif choice == 6:
        setattr(msg.palm, str(rng.choice(["x", "y", "z"])), float(rng.choice([NAN, INF, 1e200])))
        kind = "palm not finite or 1e200 m"
    elif choice == 7:
        setattr(msg.velocity, str(rng.choice(["x", "y", "z"])), float(rng.choice([NAN, INF, -INF])))
        kind = "velocity not finite"
    elif choice == 8:
        if rng.random() < 0.5:
            frame, kind = _bad_frame(rng, frame)
        else:
            frame, kind = "hostile_frame", "a frame tf does not know"
        for centre in msg.centers:
            centre.z += 15.0  # far from the arm however the frame is read
    else:
        stamp, kind = stamp + rospy.Duration(1e6), "stamped in the future"
        msg.radii[0] = -0.02  # never a geometry a node may take
    return [Shot(topics.PERSON, _stamped(msg, stamp, frame), kind)]


def _spheres(base: Base, rng: np.random.Generator, n: int) -> PersonGeometryMsg:
    """``n`` valid spheres scattered around the hand, at rest."""
    hand = base.hand[:3, 3]
    person = PersonGeometry(hand + rng.normal(0.0, 0.03, (n, 3)), np.full(n, 0.03), hand, np.zeros(3), "", 0.0)
    return person_to_msg(person, Header())


def _blank(base: Base) -> Image:
    """The companions' depth: the camera's size, every pixel without a reading."""
    return depth_to_image(np.zeros_like(base.depth))


def _keypoints(kps: np.ndarray) -> Keypoints2D:
    pixels = np.round(kps).astype(int)
    return Keypoints2D(x=pixels[:, 0].tolist(), y=pixels[:, 1].tolist())


def _vector(v: np.ndarray) -> Vector3Stamped:
    msg = Vector3Stamped()
    msg.vector.x, msg.vector.y, msg.vector.z = (float(c) for c in v)
    return msg


_VOLLEYS: dict[str, Callable[[Base, np.random.Generator, rospy.Time], list[Shot]]] = {
    COLOUR: _colour,
    DEPTH: _depth,
    INFO: _info,
    topics.JOINT_STATES: _joint_state,
    topics.TF: _tf,
    topics.EVENT: _event,
    topics.KEYPOINTS: _keypoint_volley,
    topics.HAND_PLANE: _plane_volley,
    topics.HAND_POSE: _hand_pose,
    topics.OBJECT_DEPTH: _object_depth,
    topics.BOX: _box,
    topics.TARGET_TYPED: _target,
    topics.JOINT_POSES: _joint_poses,
    topics.PERSON: _person,
}
