"""The occlusion-aware waiting pose: of the candidate configurations the one that
hides fewest hand pixels from the lab camera; candidates around a target from the config."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handover.camera import Intrinsics
from handover.config import load
from handover.geometry import quaternion_to_matrix
from handover.motion.robot import HALF_TURN, PandaRobot
from handover.motion.waiting import least_occluding, standoff_candidates
from handover.occlusion import ArmModel
from handover.scene.scene import camera_in_base

CFG = load()
LAB_CAMERA = Intrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)
ARM = ArmModel.from_config(CFG.occlusion)
CAMERA = camera_in_base(CFG)
HOME = np.array(CFG.motion.home)


@pytest.fixture(scope="module")
def robot():
    return PandaRobot(CFG.motion)


def _hand_at(mark: str) -> tuple[np.ndarray, np.ndarray]:
    """The grasp target above the palm at a desk mark, and the palm's pixels (a 45 px disc)."""
    x, y, _ = getattr(CFG.scene.marks, mark)
    palm = np.array([x, y, CFG.scene.desk_height + CFG.scene.palm_height])
    to_camera = np.linalg.inv(CAMERA)
    u, v = LAB_CAMERA.project((to_camera[:3, :3] @ palm + to_camera[:3, 3])[None])[0]
    mask = np.zeros((LAB_CAMERA.height, LAB_CAMERA.width), np.uint8)
    cv2.circle(mask, (int(u), int(v)), 45, 1, -1)
    target = np.eye(4)
    target[:3, :3] = quaternion_to_matrix(CFG.perception.target.top_down)
    target[:3, 3] = palm + [0.0, 0.0, CFG.perception.target.lift]
    return target, mask.astype(bool)


def test_standoff_candidates_put_the_tcp_at_each_offset(robot):
    target, _ = _hand_at("C")
    offsets = np.reshape(CFG.occlusion.wait_offsets, (-1, 3))
    candidates = standoff_candidates(robot, target, HOME, CFG.occlusion.wait_offsets)
    assert len(candidates) == len(offsets)  # all reachable at mark C
    for q, offset in zip(candidates, offsets, strict=True):
        assert np.linalg.norm(robot.tcp(q)[:3, 3] - target[:3, 3] - offset) < 2 * CFG.motion.ik.position_tolerance
    with pytest.raises(ValueError):
        standoff_candidates(robot, target, HOME, (0.0, 0.1))


def test_the_waiting_pose_is_the_one_that_keeps_the_hand_visible(robot):
    target, mask = _hand_at("C")
    candidates = standoff_candidates(robot, target, HOME, CFG.occlusion.wait_offsets)
    scores = [least_occluding([q], mask, LAB_CAMERA, CAMERA, robot, ARM)[1] for q in candidates]
    hiding = candidates[int(np.argmax(scores))]
    assert max(scores) > 0.5 * mask.sum(), "some standoff at mark C stands between camera and hand"
    chosen, hidden = least_occluding([hiding, *candidates], mask, LAB_CAMERA, CAMERA, robot, ARM)
    assert hidden == min(scores) == 0 and not np.allclose(chosen, hiding)
    visible = [q for q, s in zip(candidates, scores, strict=True) if s == 0]
    first, _ = least_occluding(visible, mask, LAB_CAMERA, CAMERA, robot, ARM)
    assert np.allclose(first, visible[0]), "a tie goes to the preferred (earlier) candidate"


def test_least_occluding_refuses_bad_input(robot):
    _, mask = _hand_at("A")
    with pytest.raises(ValueError):
        least_occluding([], mask, LAB_CAMERA, CAMERA, robot, ARM)
    with pytest.raises(ValueError):
        least_occluding([HOME], mask[:100], LAB_CAMERA, CAMERA, robot, ARM)


def test_a_standoff_keeps_the_wrist_of_a_target_reached_half_turned(robot):
    target, _ = _hand_at("C")
    turned = robot.ik(target @ HALF_TURN, HOME)  # the arm at the target, half turned
    for q in standoff_candidates(robot, target, turned, CFG.occlusion.wait_offsets):
        assert np.max(np.abs(q - turned)) < 1.5, "a standoff turns the wrist round"
