"""What the perception nodes send each other at 30 Hz, where their latency goes: the masked depth in
the camera's encoding, the depth segmenter without the colour image, the cube mask of the ROI,
and a MediaPipe detector warmed up before the first camera frame."""

from __future__ import annotations

import numpy as np
import pytest
from perception_synth import INTR, palm_pose, render

from handover import config
from handover.perception import PerceptionError
from handover.perception.box import object_points, oriented_box
from handover.perception.hands import MediaPipeHandDetector
from handover.perception.segment import DepthSegmenter, extract, make_segmenter, palm_region
from handover.ros.convert import depth_to_image, depth_to_image_like, image_to_depth_m
from handover.scene import Scene

CFG = config.load().perception
SEG = make_segmenter(CFG.segment)


def test_the_masked_depth_keeps_the_cameras_encoding_and_its_values():
    frame = render(palm_pose(tilt_deg=10))
    mm = np.round(frame.depth * 1000).astype(np.uint16)
    for camera in (depth_to_image(mm), depth_to_image(mm.astype(np.float32) / 1000)):
        depth = image_to_depth_m(camera)
        ex = extract(None, depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG, SEG)
        sent = depth_to_image_like(ex.object_depth, camera)
        assert (sent.encoding, sent.header) == (camera.encoding, camera.header)
        # millimetres in, millimetres out: nothing lost, and half the bytes of 32FC1
        np.testing.assert_array_equal(image_to_depth_m(sent), ex.object_depth)
        assert len(sent.data) == mm.size * (2 if camera.encoding == "16UC1" else 4)
        box = oriented_box(
            object_points(image_to_depth_m(sent), INTR, ex.hand_pose, CFG.extractor.cube_delta), ex.hand_pose, CFG.box
        )
        assert np.linalg.norm(box.centre - frame.centre) < 0.01


def test_the_depth_segmenter_needs_no_colour_and_a_colour_segmenter_refuses_without():
    frame = render(palm_pose(yaw_deg=30))
    with_colour = extract(frame.rgb, frame.depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG, SEG)
    without = extract(None, frame.depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG, SEG)
    assert not SEG.uses_colour
    assert with_colour.object_pixels > 100
    np.testing.assert_array_equal(without.object_depth, with_colour.object_depth)
    np.testing.assert_array_equal(without.hand_pose, with_colour.hand_pose)

    class ColourSegmenter(DepthSegmenter):
        uses_colour = True

    with pytest.raises(PerceptionError, match="needs the colour image"):
        extract(None, frame.depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG, ColourSegmenter(CFG.segment))


def test_the_roi_keeps_only_points_inside_the_cube_around_the_hand():
    frame = render(palm_pose())  # the desk 30 cm behind the palm, beyond the 12 cm cube
    region = palm_region(frame.depth, frame.keypoints, frame.palm[:3, 2], INTR, CFG)
    u0, v0, u1, v1 = region.roi
    delta = CFG.extractor.cube_delta
    inside = region.points[region.valid]
    assert len(inside) > 1000
    assert np.abs(inside - region.position).max() <= delta + 1e-6
    outside = region.points[~region.valid & (frame.depth[v0:v1, u0:u1] > 0)]
    assert len(outside) > 1000, "the desk should be in the ROI's pixels"
    assert np.all(np.abs(outside - region.position).max(axis=1) > delta - 1e-6)


def test_a_warmed_up_detector_finds_the_hand_on_the_first_camera_frame_as_a_cold_one_does():
    cfg = config.load()
    rgb, _, gt = Scene(cfg, "N", "jenga", "rest15", seed=1).frame(0)
    first, tracked = [], []
    for warm in (False, True):
        detector = MediaPipeHandDetector(cfg.perception.hands)
        try:
            if warm:
                detector.warm_up()
            first.append(detector.detect(rgb, 1.0))
            tracked.append(detector.detect(rgb, 1.0 + 1 / 30))
            if warm:  # time back to the warm-up's stamp: a fresh graph, the hand still found
                assert detector.detect(rgb, 0.0) is not None
        finally:
            detector.close()
    assert all(hand is not None for hand in first + tracked)
    assert np.max(np.abs(first[1].keypoints - first[0].keypoints)) < 1.0
    assert np.max(np.abs(tracked[1].keypoints - gt.keypoints_px)) < 12.0
