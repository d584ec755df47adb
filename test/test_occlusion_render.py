"""Algorithm 5: the arm's silhouette lands on the right pixels, and bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from handover.camera import Intrinsics
from handover.config import load
from handover.geometry import OPTICAL_IN_LINK, pose7_to_matrix
from handover.motion.robot import JOINT_POSE_FRAMES, PandaRobot
from handover.occlusion import ArmModel, hidden_pixels, project_arm, silhouette_mask

INTR = Intrinsics(640, 480, 600.0, 600.0, 320.0, 240.0)
GREY = np.full((480, 640, 3), 200, dtype=np.uint8)
BLACK = (0, 0, 0)


def arm(radii, skip=(), joint_circles=False) -> ArmModel:
    return ArmModel(tuple(radii), frozenset(skip), 0.01, joint_circles)


def test_horizontal_link_covers_its_projected_rectangle():
    # A 0.2 m link at 1 m, radius 0.02 m: u 260..380, v 228..252 at f = 600 px.
    points = np.array([[-0.1, 0.0, 1.0], [0.1, 0.0, 1.0]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02, 0.02]), BLACK)
    drawn = np.all(out == 0, axis=2)
    v, u = np.nonzero(drawn)
    assert (u.min(), u.max()) == pytest.approx((260, 380), abs=1)
    assert (v.min(), v.max()) == pytest.approx((228, 252), abs=1)
    assert drawn.sum() == pytest.approx(121 * 25, rel=0.03)
    assert np.all(out[~drawn] == 200), "pixels outside the silhouette changed"
    assert np.all(GREY == 200), "the input image was modified"
    assert sil.behind == ()


def test_tapered_link_uses_each_end_radius():
    # Vertical link from v = 180 to v = 300 with radius 0.05 m at the top, 0.01 m at the bottom.
    points = np.array([[0.0, -0.1, 1.0], [0.0, 0.1, 1.0]])
    out, _ = project_arm(GREY, INTR, points, arm([0.05, 0.01]), BLACK)
    drawn = np.all(out == 0, axis=2)
    top = np.nonzero(drawn[182])[0]
    bottom = np.nonzero(drawn[298])[0]
    assert top.max() - top.min() == pytest.approx(2 * 30 * (1 - 2 / 120) + 2 * 6 * 2 / 120, abs=2)
    assert bottom.max() - bottom.min() < 0.3 * (top.max() - top.min())


def test_joint_circles_join_links_at_their_radius():
    points = np.array([[-0.1, 0.0, 1.0], [0.1, 0.0, 1.0]])
    without, _ = project_arm(GREY, INTR, points, arm([0.02, 0.02]), BLACK)
    with_, sil = project_arm(GREY, INTR, points, arm([0.02, 0.02], joint_circles=True), BLACK)
    assert np.all(without[240, 250] == 200)
    assert np.all(with_[240, 250] == 0), "the disc at the link end (radius 12 px) is missing"
    assert np.all(with_[240, 246] == 200)
    assert sil.discs[:, 2] == pytest.approx([12.0, 12.0])


def test_colour_is_the_configured_one():
    points = np.array([[-0.1, 0.0, 1.0], [0.1, 0.0, 1.0]])
    out, _ = project_arm(GREY, INTR, points, arm([0.02, 0.02]), (255, 0, 10))
    assert tuple(out[240, 320]) == (255, 0, 10)


def test_segment_behind_the_camera_is_skipped_and_reported():
    points = np.array([[0.0, 0.0, -0.5], [0.0, 0.0, 1.0], [0.1, 0.0, 1.0]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02, 0.02, 0.02]), BLACK)
    assert sil.behind == (0,)
    assert len(sil.quads) == 1
    assert np.all(out[240, 350] == 0), "the segment in front of the camera must still be drawn"
    assert np.all(out[100, 320] == 200)


def test_skip_pairs_are_not_drawn():
    points = np.array([[-0.2, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.2, 1.0]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02] * 3, skip=[1]), BLACK)
    assert len(sil.quads) == 1
    assert np.all(out[240, 260] == 0)
    assert np.all(out[300, 320] == 200), "pair 1 is in skip_pairs and must not be drawn"


def test_link_along_the_optical_axis_gives_no_nan():
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.2]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02, 0.02], joint_circles=True), BLACK)
    assert np.all(np.isfinite(sil.quads)) and np.all(np.isfinite(sil.discs))
    assert np.all(out[240, 320] == 0)


@pytest.mark.parametrize(
    ("image", "points", "why"),
    [
        (np.zeros((480, 640), np.uint8), np.zeros((2, 3)) + [0, 0, 1], "grey image"),
        (np.zeros((240, 320, 3), np.uint8), np.zeros((2, 3)) + [0, 0, 1], "size differs from camera_info"),
        (GREY, np.zeros((3, 3)) + [0, 0, 1], "more points than radii"),
        (GREY, np.zeros((2, 2)), "2D points"),
    ],
)
def test_bad_input_is_refused(image, points, why):
    with pytest.raises(ValueError):
        project_arm(image, INTR, points, arm([0.02, 0.02]), BLACK)


def test_absurd_points_are_skipped_not_wrapped_around():
    # 1e9 m off-axis would overflow OpenCV's fixed-point coordinates and draw anywhere.
    points = np.array([[1e9, 0.0, 1.0], [0.1, 0.0, 1.0], [0.1, 0.1, 1.0]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02] * 3), BLACK)
    assert sil.behind == (0,)
    assert np.all(out[240, 200] == 200)
    assert np.all(out[300, 380] == 0)


def test_nan_points_are_skipped_not_drawn():
    points = np.array([[np.nan, 0.0, 1.0], [0.1, 0.0, 1.0]])
    out, sil = project_arm(GREY, INTR, points, arm([0.02, 0.02]), BLACK)
    assert sil.behind == (0,)
    assert np.all(out == 200)


def test_hidden_pixels_scores_the_overlap_with_a_mask():
    points = np.array([[-0.1, 0.0, 1.0], [0.1, 0.0, 1.0]])
    model = arm([0.02, 0.02])
    hand = np.zeros((480, 640), bool)
    hand[230:250, 300:340] = True  # fully under the link
    assert hidden_pixels(hand, INTR, points, model) == 20 * 40
    hand[:] = False
    hand[400:420, 300:340] = True  # far below it
    assert hidden_pixels(hand, INTR, points, model) == 0


# --- the real arm: the Panda seen from the lab's camera (SPEC 6, 7) ---

HOME = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
OVER_THE_DESK = (0.25, 0.8, 0.0, -1.2, 0.0, 2.0, 0.785)  # gripper at about (0.73, 0.19, 0.24)
LAB_CAMERA = Intrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)


@pytest.fixture(scope="module")
def link_origins():
    """The /joint_poses origins (panda_link0) the motion node publishes for a configuration."""
    robot = PandaRobot(load().motion)
    return lambda joints: robot.joint_pose_origins(np.asarray(joints, dtype=float))


def in_camera(points_base: np.ndarray) -> np.ndarray:
    frames = load().frames
    base_to_cam = (
        pose7_to_matrix(frames.marker_table_in_base)
        @ pose7_to_matrix(frames.camera_link_in_marker_table)
        @ OPTICAL_IN_LINK
    )
    return (np.linalg.inv(base_to_cam) @ np.c_[points_base, np.ones(len(points_base))].T).T[:, :3]


def test_skip_pairs_are_exactly_the_zero_length_pairs_of_the_panda(link_origins):
    cfg = load().occlusion
    lengths = np.linalg.norm(np.diff(link_origins(HOME), axis=0), axis=1)
    assert len(cfg.radii) == len(JOINT_POSE_FRAMES)
    assert tuple(np.nonzero(lengths < 1e-9)[0]) == tuple(cfg.skip_pairs)


def test_arm_reaching_over_the_desk_hides_part_of_the_lab_camera_image(link_origins):
    cfg = load().occlusion
    cam = in_camera(link_origins(OVER_THE_DESK))
    out, sil = project_arm(GREY, LAB_CAMERA, cam, ArmModel.from_config(cfg), tuple(cfg.colour))
    assert sil.behind == ()
    assert len(sil.quads) == len(JOINT_POSE_FRAMES) - 1 - len(cfg.skip_pairs)
    covered = silhouette_mask(LAB_CAMERA, sil)
    assert np.all(out[covered] == 0) and np.all(out[~covered] == 200)
    assert 0.01 < covered.mean() < 0.5, "the arm enters the image, it does not fill it"
    u, v = LAB_CAMERA.project(cam[-1])
    assert LAB_CAMERA.contains(np.array([u, v])) and covered[int(v), int(u)], "the gripper is not drawn"


def test_arm_at_home_is_out_of_the_lab_camera_view(link_origins):
    # Why Algorithm 8 retreats home: from there the camera sees the hand again.
    cfg = load().occlusion
    out, _ = project_arm(GREY, LAB_CAMERA, in_camera(link_origins(HOME)), ArmModel.from_config(cfg), (0, 0, 0))
    assert np.all(out == 200)
