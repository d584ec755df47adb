"""The real MediaPipe HandLandmarker (Tasks bundle from set-up, VIDEO mode) reads the generated
rest15 bags: the hand is found in >= 95 % of the frames and keypoint 9 lands within 8 px of the
ground truth. Shortened bags (the first dwell and the move to the second mark) keep it under ~60 s."""

from __future__ import annotations

import pytest

from handover import config
from handover.perception.hands import model_path
from handover.ros.tools import make_scene_bag as msb

CFG = config.load()
pytestmark = pytest.mark.skipif(
    not model_path(CFG.perception.hands).is_file(), reason="HandLandmarker bundle missing (scripts/setup.sh)"
)


@pytest.mark.parametrize("trajectory, obj", [("N", "marker"), ("Z", "ball"), ("C", "jenga")])
def test_mediapipe_finds_the_hand_on_a_rest15_bag(tmp_path, trajectory, obj):
    path = tmp_path / "rest15.bag"
    args = ["--trajectory", trajectory, "--object", obj, "--profile", "rest15", "--duration", "8", "-o", str(path)]
    assert msb.main(args) == 0
    figures = msb.check_bag(path, CFG)
    assert figures["frames"] == 240
    assert figures["detection_rate"] >= 0.95
    assert figures["kp9_error_px"]["p95"] <= 8.0
    assert figures["reprojection_px"]["max"] < 3.0
    assert figures["knuckle_depth_error_m"]["median"] < 0.01
