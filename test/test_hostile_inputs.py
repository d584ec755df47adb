"""Malformed input: each message that once stopped or blinded a node, refused at the boundary
with a reason, and the library function it reached turning it into its own error."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rospy
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from handover.msg import PersonGeometry as PersonGeometryMsg
from perception_synth import INTR, palm_pose, render
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header

from handover.camera import Intrinsics
from handover.config import load
from handover.motion.robot import ARM_JOINTS
from handover.motion.timing import JointHistory, Limits, PlanningError, stop_trajectory
from handover.occlusion import FrameMatcher, Pairing
from handover.perception import PerceptionError
from handover.perception.box import oriented_box
from handover.perception.segment import extract, finger_mask, make_segmenter
from handover.ros import validate
from handover.ros.convert import InputError, camera_info, person_to_msg, rgb_to_image
from handover.safety.person import hand_spheres

CFG = load()
INPUTS = CFG.inputs
LIMITS = Limits.from_config(CFG.motion)
HOME = np.asarray(CFG.motion.home)


# -- the library functions the triggers reached -----------------------------------------
@pytest.mark.parametrize("speed", [1e6, 1e300])
def test_a_stop_from_an_absurd_velocity_is_bounded_and_within_the_limits(speed):
    v = np.zeros(7)
    v[3] = speed
    start = time.perf_counter()
    stop = stop_trajectory(HOME, v, LIMITS, CFG.motion.timing)
    assert time.perf_counter() - start < 0.1
    longest = float(np.max(LIMITS.velocity / LIMITS.acceleration))
    assert stop.duration <= longest + 1e-9
    assert len(stop.times) <= math.ceil(longest / CFG.motion.timing.sample_period) + 2
    assert np.all(np.abs(stop.accelerations) <= LIMITS.acceleration * (1 + 1e-9))
    assert np.all(np.isfinite(stop.positions)) and np.all(stop.velocities[-1] == 0.0)


def test_a_stop_from_a_non_finite_state_is_a_planning_error():
    with pytest.raises(PlanningError, match="non-finite"):
        stop_trajectory(HOME, np.full(7, np.nan), LIMITS, CFG.motion.timing)


def test_object_points_on_a_line_of_the_palm_plane_are_no_box_not_a_qhull_error():
    # a palm edge-on to the camera: the object's points stand in the plane through the normal
    hand = np.eye(4)
    hand[:3, 3] = (0.0, 0.0, 0.5)
    along, up = np.meshgrid(np.linspace(-0.03, 0.03, 60), np.linspace(0.0, 0.03, 30))
    points = np.column_stack((along.ravel(), np.zeros(along.size), 0.5 + up.ravel()))
    with pytest.raises(PerceptionError, match="line"):
        oriented_box(points, hand, CFG.perception.box)


def test_a_finger_wider_than_the_roi_is_a_perception_error_not_an_opencv_one():
    keypoints = np.random.default_rng(0).uniform(0, 100, (21, 2))
    seg = CFG.perception.segment
    with pytest.raises(PerceptionError, match="implausible"):
        finger_mask((480, 640), keypoints, seg.finger_keypoints, seg.finger_radius * 1e7 / 0.5)


def test_a_focal_length_of_ten_million_pixels_gives_a_perception_error_through_the_chain():
    frame = render(palm_pose())
    huge = Intrinsics(INTR.width, INTR.height, 1e7, 1e7, INTR.cx, INTR.cy)
    with pytest.raises(PerceptionError):
        extract(None, frame.depth, frame.keypoints, frame.palm[:3, 2], huge, CFG.perception, _segmenter())


def test_a_huge_hand_plane_vector_gives_a_finite_hand_pose_and_is_refused_at_the_boundary():
    frame = render(palm_pose())
    normal = frame.palm[:3, 2] * 1e200
    ex = extract(None, frame.depth, frame.keypoints, normal, INTR, CFG.perception, _segmenter())
    assert np.all(np.isfinite(ex.hand_pose))
    with pytest.raises(InputError, match="not a direction"):
        validate.direction(Vector3(1e200, 0.0, 0.0), INPUTS)


def _segmenter():
    return make_segmenter(CFG.perception.segment)


def _points(tag: float) -> np.ndarray:
    return np.full((11, 3), tag)


def test_joint_poses_from_the_future_are_refused_and_occlusion_goes_on():
    m = FrameMatcher(0.02, 0.1, history=5, time_jump=INPUTS.time_jump)
    for k in range(10):
        m.add_poses(1e6 + k, _points(-1.0), now=1.0)  # would evict every real pose
    assert all("ahead of the clock" in note for note in m.take_notes())
    m.add_poses(1.0, _points(1.0), now=1.0)
    (r,) = m.add_frame(1.0, "f", now=1.0)
    assert r.pairing is Pairing.MATCHED and r.points[0, 0] == 1.0


def test_time_going_back_restarts_the_joint_pose_history_with_a_note():
    m = FrameMatcher(0.02, 0.1, history=60, time_jump=INPUTS.time_jump)
    for k in range(60):
        m.add_poses(100.0 + k / 30, _points(2.0), now=100.0 + k / 30)
    assert m.take_notes() == []
    m.add_poses(1.0, _points(1.0), now=1.0)  # the bag restarted: sim time and stamps back at 1 s
    (note,) = m.take_notes()
    assert "restarted" in note
    (r,) = m.add_frame(1.0, "f", now=1.0)
    assert r.pairing is Pairing.MATCHED and r.points[0, 0] == 1.0


def test_a_frame_queued_when_the_clock_goes_back_still_comes_out():
    m = FrameMatcher(0.02, 0.1, history=60, time_jump=INPUTS.time_jump)
    m.add_poses(100.0, _points(1.0), now=100.0)
    assert m.add_frame(100.5, "waiting", now=100.0) == []
    (r,) = m.poll(now=1.0)  # the bag restarted: the frame would wait for 100.1 s to come back
    assert r.frame == "waiting" and "clock went back" in m.take_notes()[0]
    m.add_poses(1.0, _points(1.0), now=1.0)
    (r,) = m.add_frame(1.0, "next", now=1.0)
    assert r.pairing is Pairing.MATCHED


def test_joint_history_refuses_future_stamps_and_restarts_when_time_goes_back():
    h = JointHistory(horizon=2.0, time_jump=INPUTS.time_jump)
    assert h.add(10.0, HOME, now=10.0) is None
    assert "ahead of the clock" in h.add(1e9, HOME + 1.0, now=10.0)
    assert np.allclose(h.at(10.0, 0.2), HOME), "the future state took the history over"
    assert "restarted" in h.add(1.0, HOME + 0.5, now=1.0)
    assert np.allclose(h.at(1.0, 0.2), HOME + 0.5)


# -- the checks at the boundary -----------------------------------------------------------------
def _image(width=640, height=480, encoding="rgb8") -> Image:
    return rgb_to_image(np.zeros((height, width, 3), np.uint8), encoding=encoding)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"height": 0}, "size"),
        ({"width": 0}, "size"),
        ({"step": 100}, "step"),
        ({"encoding": "yuv422"}, "encoding"),
        ({"data": b"\0" * 10}, "bytes"),
        ({"width": 100000, "step": 300000}, "size"),
    ],
)
def test_a_malformed_colour_image_is_refused_with_its_reason(change, reason):
    msg = _image()
    for key, value in change.items():
        setattr(msg, key, value)
    with pytest.raises(InputError, match=reason):
        validate.rgb(msg, INPUTS)


def test_an_empty_image_is_refused_even_by_the_bare_conversion():
    from handover.ros.convert import image_to_rgb

    msg = _image()
    msg.height = 0
    with pytest.raises(InputError, match="empty"):
        image_to_rgb(msg)


def test_depth_images_are_checked_like_colour_ones():
    msg = Image(width=640, height=0, encoding="16UC1", step=1280)
    with pytest.raises(InputError, match="size"):
        validate.depth(msg, INPUTS)


def _info(**k) -> CameraInfo:
    msg = camera_info(INTR)
    for key, value in k.items():
        setattr(msg, key, value)
    return msg


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (_info(K=[1e7, 0, 320, 0, 1e7, 240, 0, 0, 1]), "focal"),
        (_info(K=[float("nan")] * 9), "finite"),
        (_info(K=[615, 0, 5000, 0, 615, 240, 0, 0, 1]), "principal"),
        (_info(width=0), "size"),
        (_info(K=[615.0] * 4), "9"),
    ],
)
def test_a_malformed_camera_info_is_refused_with_its_reason(msg, reason):
    with pytest.raises(InputError, match=reason):
        validate.camera_info(msg, INPUTS)


def test_the_cameras_own_info_passes():
    assert validate.camera_info(_info(), INPUTS) == INTR


@pytest.mark.parametrize(
    ("position", "quaternion", "reason"),
    [
        ((0.0, 0.0, 0.5), (0.0, 0.0, 0.0, 0.0), "unit quaternion"),
        ((0.0, 0.0, 0.5), (0.0, 0.0, 0.0, 2.0), "unit quaternion"),
        ((0.0, 0.0, 0.5), (float("nan"), 0.0, 0.0, 1.0), "unit quaternion"),
        ((float("inf"), 0.0, 0.5), (0.0, 0.0, 0.0, 1.0), "finite"),
        ((1e200, 0.0, 0.5), (0.0, 0.0, 0.0, 1.0), "beyond"),
    ],
)
def test_a_malformed_pose_is_refused_with_its_reason(position, quaternion, reason):
    with pytest.raises(InputError, match=reason):
        validate.pose(Pose(position=Vector3(*position), orientation=Quaternion(*quaternion)), INPUTS)


def test_a_pose_with_a_slightly_unnormalised_quaternion_passes_as_a_rotation():
    m = validate.pose(Pose(orientation=Quaternion(0.0, 0.0, 0.0, 1.005)), INPUTS)
    assert np.allclose(m, np.eye(4))


@pytest.mark.parametrize(("frame", "reason"), [("", "empty"), ("/camera_color_optical_frame", "starts with")])
def test_frame_ids_tf2_refuses_are_refused_before_tf2_is_asked(frame, reason):
    with pytest.raises(InputError, match=reason):
        validate.frame_id(frame)


def test_a_stamp_ahead_of_the_clock_is_refused_and_a_clock_at_zero_compares_nothing():
    header = Header(stamp=rospy.Time.from_sec(100.0))
    with pytest.raises(InputError, match="ahead"):
        validate.stamp(header, 10.0, INPUTS)
    assert validate.stamp(header, 0.0, INPUTS) == 100.0


def test_box_sizes_and_scores_out_of_range_are_refused():
    for bad in (Vector3(-0.01, 0.02, 0.02), Vector3(float("nan"), 0.0, 0.0), Vector3(1e30, 0.0, 0.0)):
        with pytest.raises(InputError):
            validate.size(bad, INPUTS)
    for bad in (float("nan"), -0.1, 1.5):
        with pytest.raises(InputError, match="probability"):
            validate.probability(bad)


def _person(**change) -> PersonGeometryMsg:
    kps = np.random.default_rng(2).normal(0.0, 0.03, (21, 3)) + [0.0, 0.0, 0.6]
    geometry = hand_spheres(kps, np.array([0.1, 0.0, 0.0]), "camera_color_optical_frame", 5.0, CFG.safety.person)
    msg = person_to_msg(geometry, Header(stamp=rospy.Time.from_sec(5.0), frame_id="camera_color_optical_frame"))
    for key, value in change.items():
        setattr(msg, key, value)
    return msg


def test_the_persons_geometry_passes_its_message_unchanged():
    msg = _person()
    person = validate.person(msg, INPUTS)
    assert person.frame == "camera_color_optical_frame" and person.stamp == 5.0
    np.testing.assert_allclose(person.centers, [(c.x, c.y, c.z) for c in msg.centers])
    np.testing.assert_allclose(person.radii, msg.radii)
    np.testing.assert_allclose(person.velocity, [0.1, 0.0, 0.0])


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"centers": []}, "0 sphere centres"),
        ({"radii": [0.02]}, "radii"),
        ({"radii": [0.02] * 68 + [-0.01]}, "radius"),
        ({"radii": [0.02] * 68 + [float("nan")]}, "radius"),
        ({"centers": [Point(float("nan"), 0.0, 0.0)] * 69}, "not finite"),
        ({"palm": Point(1e6, 0.0, 0.0)}, "palm"),
        ({"velocity": Vector3(float("inf"), 0.0, 0.0)}, "velocity"),
        ({"header": Header(frame_id="")}, "frame_id"),
        (
            {"centers": [Point(0.0, 0.0, 0.6)] * (INPUTS.max_spheres + 1), "radii": [0.02] * (INPUTS.max_spheres + 1)},
            "spheres, more than",
        ),
    ],
)
def test_a_malformed_person_geometry_is_refused_with_its_reason(change, reason):
    assert len(_person().centers) == 69  # the sizes the changes above assume
    with pytest.raises(InputError, match=reason):
        validate.person(_person(**change), INPUTS)


def test_keypoints_must_be_the_21_of_one_hand():
    assert validate.keypoints(list(range(21)), list(range(21))).shape == (21, 2)
    with pytest.raises(InputError, match="21"):
        validate.keypoints([1, 2], [1, 2])


def _joints(**k) -> JointState:
    msg = JointState(name=list(ARM_JOINTS), position=HOME.tolist(), velocity=[0.0] * 7)
    for key, value in k.items():
        setattr(msg, key, value)
    return msg


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (_joints(position=HOME.tolist()[:5]), "positions"),
        (_joints(velocity=[0.0] * 3), "velocities"),
        (_joints(position=[float("nan")] * 7), "finite"),
        (_joints(position=[10.0] * 7), "position"),
        (_joints(velocity=[1e6] + [0.0] * 6), "velocity"),
        (_joints(name=list(ARM_JOINTS[:6])), "missing"),
        (_joints(name=[ARM_JOINTS[0]] * 7), "repeated"),
    ],
)
def test_a_malformed_joint_state_is_refused_with_its_reason(msg, reason):
    with pytest.raises(InputError, match=reason):
        validate.joint_state(msg, ARM_JOINTS, CFG.motion.velocity_limits, INPUTS)


def test_joint_states_in_any_order_or_of_another_device_are_read_as_such():
    order = list(reversed(ARM_JOINTS))
    msg = JointState(name=order, position=HOME[::-1].tolist(), velocity=[])
    q, v = validate.joint_state(msg, ARM_JOINTS, CFG.motion.velocity_limits, INPUTS)
    assert np.allclose(q, HOME) and np.all(v == 0.0)
    gripper = JointState(name=["panda_finger_joint1"], position=[0.04])
    assert validate.joint_state(gripper, ARM_JOINTS, CFG.motion.velocity_limits, INPUTS) is None


def test_an_image_whose_data_does_not_hold_it_is_refused_whatever_its_encoding():
    msg = _image(encoding="rgb8")
    msg.encoding = "yuv422"  # an encoding no node draws on: the layout alone is checked
    assert validate.layout(msg, INPUTS) is msg
    msg.data = msg.data[:100]
    with pytest.raises(InputError, match="bytes"):
        validate.layout(msg, INPUTS)


def test_a_box_is_refused_for_any_of_its_fields():
    from handover.msg import BoundingBox3DStamped

    good = BoundingBox3DStamped(center=Pose(orientation=Quaternion(0.0, 0.0, 0.0, 1.0)), probability=0.9)
    good.header.frame_id = "camera_color_optical_frame"
    good.size = Vector3(0.07, 0.03, 0.02)
    frame, pose, size, score = validate.box(good, INPUTS)
    assert frame == good.header.frame_id and np.allclose(pose, np.eye(4)) and score == pytest.approx(0.9)
    good.center.orientation.w = 0.0
    with pytest.raises(InputError, match="quaternion"):
        validate.box(good, INPUTS)


def test_the_storm_is_seeded_serialisable_and_never_a_valid_command_in_disguise():
    import io

    from handover.fsm import parse_event
    from handover.ros import topics
    from handover.ros.storm import scene_base, storm

    base = scene_base(CFG)
    now = rospy.Time.from_sec(1700000000.0)
    volleys = list(storm(base, 600, seed=3, now=lambda: now))
    again = [[s.kind for s in v] for v in storm(base, 600, seed=3, now=lambda: now)]
    assert [[s.kind for s in v] for v in volleys] == again
    shots = [s for v in volleys for s in v if s.kind]
    assert len(shots) == 600 and len({s.topic for s in shots}) == 14
    for shot in (s for v in volleys for s in v):
        shot.msg.serialize(io.BytesIO())
    for shot in shots:
        if shot.topic == topics.EVENT:
            assert parse_event(shot.msg.data) is None
        elif shot.topic == topics.JOINT_STATES:
            with pytest.raises(InputError):
                validate.joint_state(shot.msg, ARM_JOINTS, CFG.motion.velocity_limits, INPUTS)
        elif shot.topic == topics.TARGET_TYPED:
            with pytest.raises(InputError):
                validate.frame_id(shot.msg.posestamped.header.frame_id)
                validate.pose(shot.msg.posestamped.pose, INPUTS)
        elif shot.topic == topics.BOX:
            with pytest.raises(InputError):
                validate.stamp(shot.msg.header, now.to_sec(), INPUTS)
                validate.box(shot.msg, INPUTS)
        elif shot.topic == topics.PERSON and shot.msg.header.frame_id == "hostile_frame":
            assert min(c.z for c in shot.msg.centers) > 10.0  # tf refuses it; were it read, far from the arm
        elif shot.topic == topics.PERSON:
            with pytest.raises(InputError):
                validate.stamp(shot.msg.header, now.to_sec(), INPUTS)
                validate.person(shot.msg, INPUTS)
