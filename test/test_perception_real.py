"""Perception on real data (test/data/real, see its PROVENANCE.md) and on the message encodings.

The photos show open palms (hand0, the two hands of google_sample_woman_hands, which the
single-hand detector may take either of) and gestures that offer nothing (pointing, thumbs up
and down, victory); the two real RGB-D clips a person grasping a toy from above, the back of
the hand to the camera. Only the open palms are offered; the clips never give a target, held
still or not, with either hand landmark model (``perception.hands.landmarks``). The clips'
figures are printed (``pytest -s``, and ``make test`` prints them through ``rosrun handover
perceive_frames``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
from perception_synth import INTR, palm_pose, render

from handover.camera import Intrinsics
from handover.config import load, with_values
from handover.perception import PerceptionError
from handover.perception.hands import MediaPipeHandDetector, hand_position, judge_offer, palm_plane_from_depth
from handover.perception.person import forearm_direction, lift_keypoints
from handover.perception.recording import held, read_folder, run_chain
from handover.scene import camera_in_base

# Real photos, depth and RGB-D clips shipped with the tests (test/data/real/PROVENANCE.md)
DATA = Path(__file__).resolve().parent / "data" / "real"
CFG = load().perception
OFFERED = {"hand0", "google_sample_woman_hands"}  # open palms; every other photo is a gesture
PALM_SIDE = OFFERED | {"victory"}  # photos whose palm visibly faces the camera
CLIPS = sorted((DATA / "real_rgbd").glob("*_4s"))
CLIP_INTR = Intrinsics(640, 480, 570.0, 570.0, 319.5, 239.5)  # PROVENANCE.md's assumption
CLIP_RATE = 10.0  # [Hz]


@pytest.mark.parametrize("image", sorted((DATA / "hands").glob("*.jpg")), ids=lambda p: p.stem)
def test_the_detector_finds_every_hand(image):
    rgb = np.ascontiguousarray(cv2.imread(str(image))[..., ::-1])
    detector = MediaPipeHandDetector(CFG.hands)
    try:
        hand = detector.detect(rgb, 0.0)
        again = detector.detect(rgb, 0.0)  # time going back (a bag loop): recreated, not an error
    finally:
        detector.close()
    assert hand is not None and again is not None
    h, w = rgb.shape[:2]
    assert hand.keypoints.shape == (21, 2)
    assert np.all((hand.keypoints >= -0.05 * w) & (hand.keypoints <= 1.05 * np.array([w, h])))


@pytest.mark.parametrize("landmarks", ["full", "lite"])
@pytest.mark.parametrize("image", sorted((DATA / "hands").glob("*.jpg")), ids=lambda p: p.stem.split("__")[-1])
def test_only_the_open_palms_are_offered(image, landmarks):
    name = image.stem.split("__")[-1]
    rgb = np.ascontiguousarray(cv2.imread(str(image))[..., ::-1])
    detector = MediaPipeHandDetector(dataclasses.replace(CFG.hands, landmarks=landmarks))
    try:
        hand = detector.detect(rgb, 0.0)
    finally:
        detector.close()
    offer = judge_offer(hand, CFG.hands)
    print(
        f"{name}: {hand.handedness} {hand.score:.2f}, palm side {offer.palm_side}, facing {offer.facing:.0f} deg, "
        f"{offer.fingers} fingers open: {offer.refusal or 'offered'}"
    )
    assert offer.offered == (name in OFFERED), offer.refusal
    if name in PALM_SIDE:
        assert offer.palm_side and offer.normal[2] < 0  # out of the palm, towards the camera


@pytest.mark.parametrize("image", sorted((DATA / "hands").glob("*hand0.jpg")), ids=lambda p: p.stem.split("__")[-1])
def test_a_mirrored_palm_is_still_a_palm(image):
    """Mirrored, a right palm looks like a left one: the label and the landmark geometry flip
    together, so the side the camera sees stays the palm."""
    rgb = np.ascontiguousarray(cv2.imread(str(image))[:, ::-1, ::-1])
    detector = MediaPipeHandDetector(CFG.hands)
    try:
        hand = detector.detect(rgb, 0.0)
    finally:
        detector.close()
    offer = judge_offer(hand, CFG.hands)
    assert hand.handedness == "Left" and offer.palm_side and offer.offered, offer.refusal


@pytest.mark.parametrize("landmarks", ["full", "lite"])
@pytest.mark.parametrize("clip", CLIPS, ids=lambda p: p.name.split("__")[-1])
def test_a_real_clip_of_a_hand_grasping_from_above_is_never_an_offer(clip, landmarks):
    """Both models find the hand and never offer it; full also sees its back (lite takes it for
    a palm in about half the frames of one clip, and refuses it for its fingers)."""
    cfg = with_values(load(), {"perception.hands.landmarks": landmarks})
    frames = read_folder(clip)
    for name, seq in ((clip.name, frames), (f"{clip.name} held 5 s", held(frames, 10, 5.0, CLIP_RATE))):
        figures = run_chain(seq, CLIP_INTR, cfg, CLIP_RATE, camera_in_base(cfg))
        print(landmarks, figures.line(name))
        assert figures.detections >= 0.9 * len(frames)  # MediaPipe finds the hand ...
        if landmarks == "full":
            assert figures.back_side >= 0.9 * figures.detections  # ... and sees its back
        assert figures.offered == 0 and figures.published == 0 and figures.targets == 0
        assert set(figures.events) == {"start"}  # no hand_seen, object_seen, target_unreachable


@pytest.mark.parametrize("image", sorted((DATA / "depth_palm").glob("*.png")), ids=lambda p: p.stem[-6:])
def test_palm_plane_from_real_depth_is_plausible(image):
    # readme: principal point (313.683, 242.755), focal length 476.007, depth unit 0.125 mm
    depth = cv2.imread(str(image), cv2.IMREAD_UNCHANGED).astype(np.float32) * 0.000125
    intr = Intrinsics(640, 480, 476.007, 476.007, 313.683, 242.755)
    valid = depth > 0
    near = np.percentile(depth[valid], 1)
    hand = valid & (depth < near + 0.06)  # the hand is the nearest thing to the camera
    points = intr.depth_to_points(depth, hand)
    fit = palm_plane_from_depth(
        points,
        CFG.segment.palm_plane_threshold,
        200,
        CFG.segment.palm_plane_min_inliers,
        CFG.segment.palm_plane_rounds,
        CFG.segment.palm_plane_lower_share,
    )
    assert fit is not None
    centre, normal = fit
    assert normal[2] < 0
    assert np.degrees(np.arccos(-normal[2])) < 60  # an open palm shown to the camera
    inliers = np.abs((points - centre) @ normal) < 0.01
    assert inliers.mean() > 0.3 and abs(centre[2] - np.median(points[:, 2])) < 0.05


def test_colour_and_depth_encodings_give_the_same_box():
    from handover.perception.box import object_points, oriented_box
    from handover.perception.segment import extract, make_segmenter
    from handover.ros.convert import EncodingError, depth_to_image, image_to_depth_m, image_to_rgb, rgb_to_image

    frame = render(palm_pose(tilt_deg=10))
    seg = make_segmenter(CFG.segment)
    sizes = []
    for colour in ("rgb8", "bgr8"):
        for depth_msg in (depth_to_image(np.round(frame.depth * 1000).astype(np.uint16)), depth_to_image(frame.depth)):
            rgb = image_to_rgb(rgb_to_image(frame.rgb, encoding=colour))
            depth = image_to_depth_m(depth_msg)
            ex = extract(rgb, depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG, seg)
            box = oriented_box(object_points(ex.object_depth, INTR, ex.hand_pose, 0.12), ex.hand_pose, CFG.box)
            sizes.append(box.size)
    assert np.ptp(np.array(sizes), axis=0).max() < 0.003
    bad = depth_to_image(frame.depth)
    bad.encoding = "8UC3"
    with pytest.raises(EncodingError):
        image_to_depth_m(bad)


@pytest.mark.parametrize("clip", CLIPS, ids=lambda p: p.name.split("__")[-1])
def test_the_hand_depth_of_a_real_clip_never_lands_on_the_wall(clip):
    """The hand is 1.1-1.3 m from the camera, the wall behind it about 2 m: the knuckle pixel
    alone reads the wall in several frames; the depth from all keypoints never does (the frame
    is refused when they split)."""
    detector = MediaPipeHandDetector(CFG.hands)
    on_wall = refused = read = 0
    try:
        for i, (rgb, depth) in enumerate(read_folder(clip)):
            hand = detector.detect(rgb, i / CLIP_RATE)
            if hand is None:
                continue
            u, v = hand.keypoints[list(CFG.extractor.knuckles)].mean(axis=0).astype(int)
            on_wall += bool(depth[v, u] > 1.6)
            try:
                z = hand_position(depth, CLIP_INTR, hand.keypoints, CFG.extractor)[2]
            except PerceptionError:
                refused += 1
                continue
            read += 1
            assert z < 1.5, f"frame {i}: the hand read at {z:.2f} m"
    finally:
        detector.close()
    print(f"{clip.name}: knuckle pixel on the wall in {on_wall} frames; {read} hand depths read, {refused} refused")
    assert on_wall >= 3 and refused >= 3 and read >= 25


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))))


@pytest.mark.parametrize("clip", CLIPS, ids=lambda p: p.name.split("__")[-1])
def test_the_forearm_of_a_real_clip_is_found_along_the_arm(clip):
    """The person reaches in from the right, the bare forearm in full view: wherever the hand's
    depth is read, the forearm is found, pointing away from the fingers, turning little from one
    frame to the next, and mostly along the arm the depth shows (the wrist keypoint may sit at the
    arm's edge, so that the line from it runs off a thin arm now and then)."""
    person = load().safety.person
    detector = MediaPipeHandDetector(CFG.hands)
    lifted, found, on_arm, turns, previous = 0, 0, 0, [], None
    try:
        for i, (rgb, depth) in enumerate(read_folder(clip)):
            hand = detector.detect(rgb, i / CLIP_RATE)
            try:
                points = lift_keypoints(depth, CLIP_INTR, hand.keypoints, CFG.extractor) if hand else None
            except PerceptionError:
                points = None
            forearm = None if points is None else forearm_direction(depth, CLIP_INTR, hand.keypoints, points, person)
            lifted += points is not None
            if forearm is not None:
                found += 1
                assert _angle(forearm, points[12] - points[0]) > 90  # away from the (curled) fingers
                # half way to the elbow, the depth image shows the arm: its pixel's depth is the point's
                half = points[0] + 0.5 * person.forearm_length * forearm
                u, v = CLIP_INTR.project(half).astype(int)
                on_arm += bool(abs(depth[v, u] - half[2]) < 0.05)
                if previous is not None:
                    turns.append(_angle(forearm, previous))
            previous = forearm
    finally:
        detector.close()
    print(
        f"{clip.name}: forearm in {found} of {lifted} frames whose hand has depth, {on_arm} of them along the "
        f"arm; turn between frames median {np.median(turns):.1f} deg, max {np.max(turns):.1f} deg"
    )
    assert found >= 0.9 * lifted and lifted >= 25 and on_arm >= 0.8 * found
    assert np.median(turns) < 5.0 and np.max(turns) < 20.0
