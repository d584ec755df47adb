"""Perception on real data (../shared/data, PROVENANCE.md) and on the message encodings."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from perception_synth import INTR, palm_pose, render

from handover.camera import Intrinsics
from handover.config import load
from handover.perception.hands import MediaPipeHandDetector, palm_normal, palm_plane_from_depth

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
CFG = load().perception
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="shared test data not present")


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
    assert palm_normal(hand.world, CFG.hands.palm_landmarks)[2] < 0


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
