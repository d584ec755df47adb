"""The person's geometry from one frame: the keypoints lifted with the depth, the forearm seen
beyond the wrist, the palm's velocity."""

from __future__ import annotations

import numpy as np
import pytest
from perception_synth import INTR, palm_pose, render, world_landmarks

from handover.config import load
from handover.perception import PerceptionError
from handover.perception.hands import Hand
from handover.perception.person import PalmVelocity, PersonSensor, forearm_direction, lift_keypoints
from handover.safety.person import hand_spheres
from handover.scene import Scene

CFG = load()
EX = CFG.perception.extractor
PERSON = CFG.safety.person
WALL = 1.5  # [m] the wall behind the hand in the forearm frames


def test_the_keypoints_lift_onto_the_hand_also_where_the_depth_has_a_hole_or_the_wall():
    frame = render(palm_pose(tilt_deg=20), size=(0.03, 0.02, 0.015), offset=(-0.04, 0.0))
    exact = lift_keypoints(frame.depth, INTR, frame.keypoints, EX)
    # each keypoint lies on the palm plane: its distance to the plane is ~0
    normal, origin = frame.palm[:3, 2], frame.palm[:3, 3]
    assert np.max(np.abs((exact - origin) @ normal)) < 0.003
    depth = frame.depth.copy()
    u, v = np.floor(frame.keypoints[8]).astype(int)
    depth[v, u] = 0.0  # a hole under the index tip
    u, v = np.floor(frame.keypoints[12]).astype(int)
    depth[v, u] = frame.palm[2, 3] + 0.7  # the wall behind the middle tip
    holed = lift_keypoints(depth, INTR, frame.keypoints, EX)
    median = float(np.median(exact[:, 2]))
    for k in (8, 12):
        assert holed[k, 2] == pytest.approx(median)  # at the hand's median depth, not the wall's
        assert np.linalg.norm(np.cross(holed[k], exact[k])) < 1e-9  # still on the keypoint's ray
    with pytest.raises(PerceptionError, match="valid depth"):
        lift_keypoints(np.zeros_like(depth), INTR, frame.keypoints, EX)


def test_the_palm_velocity_is_the_slope_of_its_centres_and_restarts_after_a_gap():
    track = PalmVelocity(window=0.2, max_gap=0.5)
    rng = np.random.default_rng(1)
    v = np.array([0.5, -0.2, 0.1])
    out = [
        track.update(np.array([0.4, 0.0, 0.5]) + v * t + rng.normal(0, 1e-4, 3), t) for t in np.arange(0, 0.5, 1 / 30)
    ]
    np.testing.assert_array_equal(out[0], 0.0)  # one centre: unknown
    np.testing.assert_allclose(out[-1], v, atol=0.01)
    np.testing.assert_array_equal(track.update(np.zeros(3), 1.5), 0.0)  # a second's gap: unknown again
    np.testing.assert_array_equal(track.update(np.zeros(3), 1.0), 0.0)  # time went back: unknown


def test_a_hand_seen_in_frames_far_apart_keeps_its_speed():
    """A loaded chain drops frames: a lunge seen 0.23 s apart, longer than the window, still
    moves at its speed; the window's own centres count alone again once it holds two."""
    track = PalmVelocity(window=0.2, max_gap=0.5)
    rest = np.array([0.0, 0.1, 0.85])
    for t in (0.0, 0.033, 0.067, 0.1):
        track.update(rest, t)
    track.update(rest + [0.0, 0.0, -0.01], 0.267)
    lunged = track.update(rest + [0.0, 0.0, -0.16], 0.5)  # 15 cm in 0.233 s
    np.testing.assert_allclose(lunged, [0.0, 0.0, -0.15 / 0.233], rtol=1e-6)
    still = track.update(rest + [0.0, 0.0, -0.16], 0.6)  # both centres in the window: at rest
    np.testing.assert_allclose(still, 0.0, atol=1e-9)


def test_a_frame_gives_the_hand_as_spheres_any_hand_offered_or_not():
    sensor = PersonSensor(EX, CFG.safety.person)
    frame = render(palm_pose(), size=(0.03, 0.02, 0.015))
    hand = Hand(frame.keypoints, world_landmarks(frame.palm, curled=(1, 2, 3, 4)), "Left", 0.9)  # a fist
    person = sensor.update(hand, frame.depth, INTR, "camera_color_optical_frame", 2.0)
    assert person is not None and person.frame == "camera_color_optical_frame" and person.stamp == 2.0
    assert np.linalg.norm(person.palm - frame.palm[:3, 3]) < 0.05
    assert np.min(person.radii) > CFG.safety.person.sensing_uncertainty
    np.testing.assert_array_equal(person.velocity, 0.0)
    moved = sensor.update(hand, frame.depth, INTR, "camera_color_optical_frame", 2.1)
    assert np.linalg.norm(moved.velocity) < 1e-6  # the same palm 0.1 s later: at rest
    assert sensor.update(None, frame.depth, INTR, "camera_color_optical_frame", 2.2) is None
    assert sensor.update(hand, np.zeros_like(frame.depth), INTR, "camera_color_optical_frame", 2.2) is None


def _rays() -> np.ndarray:
    u, v = np.meshgrid(np.arange(INTR.width), np.arange(INTR.height))
    return np.stack(((u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones(u.shape)), axis=-1)


def _arm_frame(forearm: np.ndarray | None, behind: float = 0.0, radius: float = 0.035, length: float = 0.3):
    """A palm facing the camera at 0.55 m, its plane covering the keypoints only and narrowing to
    a wrist (the wall at WALL around it), and a cylinder (the forearm) along the unit ``forearm``
    from the wrist, its front flush with the palm, pushed ``behind`` metres further from the
    camera: (depth, keypoints)."""
    frame = render(palm_pose(), desk=WALL)
    palm, rays = frame.palm, _rays()
    r, o = palm[:3, :3], palm[:3, 3]
    hit = (rays * (o @ r[:, 2] / (rays @ r[:, 2]))[..., None] - o) @ r  # the palm plane's points, palm frame
    on_hand = (
        (hit[..., 0] > -0.075)
        & (hit[..., 0] < 0.11)
        & (np.abs(hit[..., 1]) < np.where(hit[..., 0] < -0.05, 0.03, 0.08))
    )
    depth = np.where(on_hand, frame.depth, WALL)
    if forearm is not None:
        wrist = lift_keypoints(frame.depth, INTR, frame.keypoints, EX)[0] - radius * r[:, 2] + [0.0, 0.0, behind]
        # the ray t * ray meets the cylinder |(t ray - wrist) x forearm| = radius, 0 <= axial <= length,
        # or the round wrist (a sphere of the cylinder's radius closing its end)
        ray_p = rays - (rays @ forearm)[..., None] * forearm
        wrist_p = wrist - (wrist @ forearm) * forearm
        a, b, c = np.sum(ray_p**2, axis=-1), ray_p @ wrist_p, wrist_p @ wrist_p - radius**2
        a_s, b_s, c_s = np.sum(rays**2, axis=-1), rays @ wrist, wrist @ wrist - radius**2
        with np.errstate(invalid="ignore"):
            t = (b - np.sqrt(b**2 - a * c)) / a
            ball = (b_s - np.sqrt(b_s**2 - a_s * c_s)) / a_s
        axial = (t[..., None] * rays - wrist) @ forearm
        t = np.where(np.isfinite(t) & (axial >= 0.0) & (axial <= length), t, np.inf)
        depth = np.fmin(np.fmin(depth, t), ball)  # fmin: a ray missing the ball (NaN) keeps the rest
    return depth.astype(np.float32), frame.keypoints


def _direction(away_deg: float, side_deg: float) -> np.ndarray:
    """The palm's -x (away from the fingers) turned ``away_deg`` away from the camera and
    ``side_deg`` across the hand, in the camera frame."""
    a, s = np.radians(away_deg), np.radians(side_deg)
    local = np.array([-np.cos(a) * np.cos(s), np.cos(a) * np.sin(s), -np.sin(a)])  # palm z faces the camera
    return palm_pose()[:3, :3] @ local


def _forearm(depth: np.ndarray, keypoints: np.ndarray) -> np.ndarray | None:
    return forearm_direction(depth, INTR, keypoints, lift_keypoints(depth, INTR, keypoints, EX), PERSON)


@pytest.mark.parametrize("away, side", [(0, 0), (30, 0), (45, 15), (-20, -15), (60, 0)])
def test_the_forearm_seen_beyond_the_wrist_gives_its_direction(away, side):
    truth = _direction(away, side)
    found = _forearm(*_arm_frame(truth))
    assert found is not None
    assert np.degrees(np.arccos(np.clip(found @ truth, -1.0, 1.0))) < 5.0


@pytest.mark.parametrize("behind", [None, 0.3], ids=["only the wall", "an arm far behind the wrist"])
def test_no_forearm_where_nothing_continues_the_wrist(behind):
    assert _forearm(*_arm_frame(None if behind is None else _direction(0, 0), behind=behind or 0.0)) is None


def test_a_surface_continuing_the_wrist_is_no_forearm():
    frame = render(palm_pose(), desk=WALL)  # the palm disc reaches 5 cm beyond the wrist: a stub
    assert _forearm(frame.depth, frame.keypoints) is None
    n, p = frame.palm[:3, 2], frame.palm[:3, 3]
    table = (n @ p / (_rays() @ n)).astype(np.float32)  # the hand lying on a table: no limb
    assert _forearm(table, frame.keypoints) is None


def test_the_forearm_seen_joins_the_persons_geometry():
    sensor = PersonSensor(EX, PERSON)
    truth = _direction(30, 0)
    depth, keypoints = _arm_frame(truth)
    hand = Hand(keypoints, world_landmarks(palm_pose()), "Left", 0.9)
    with_arm = sensor.update(hand, depth, INTR, "camera_color_optical_frame", 1.0)
    points = lift_keypoints(depth, INTR, keypoints, EX)
    hand_only = hand_spheres(points, np.zeros(3), "camera_color_optical_frame", 1.0, PERSON)
    assert len(with_arm.radii) > len(hand_only.radii)
    beyond = (with_arm.centers - points[0]) @ truth
    assert beyond.max() == pytest.approx(PERSON.forearm_length, abs=0.01)  # the chain reaches the elbow
    bare, _ = _arm_frame(None)
    without = sensor.update(hand, bare, INTR, "camera_color_optical_frame", 1.1)
    assert len(without.radii) == len(hand_only.radii)


@pytest.mark.parametrize("trajectory", ["N", "Z", "C", "L"])
def test_the_generated_scenes_hand_has_no_forearm(trajectory):
    # the scene draws a hand with a short wrist over the desk: no forearm may come of the desk,
    # the object or the wrist (it would stop the arm for nothing)
    scene = Scene(CFG, trajectory, "jenga", "fluid", seed=5)
    frames = range(0, scene.n_frames, scene.n_frames // 20)
    for i in frames:
        _, depth_mm, truth = scene.frame(i)
        depth = depth_mm.astype(np.float32) * 0.001
        points = lift_keypoints(depth, scene.intrinsics, truth.keypoints_px, EX)
        assert forearm_direction(depth, scene.intrinsics, truth.keypoints_px, points, PERSON) is None, i
