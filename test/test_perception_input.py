"""Bad input to the hand detector: refused with a PerceptionError, never a blinded detector."""

import numpy as np
import pytest

from handover import config
from handover.perception import PerceptionError
from handover.perception.hands import MediaPipeHandDetector
from handover.scene import Scene


def test_an_empty_image_is_refused_and_the_hand_is_still_found_after_it():
    cfg = config.load()
    rgb, _, gt = Scene(cfg, "N", "jenga", "rest15", seed=1).frame(0)
    detector = MediaPipeHandDetector(cfg.perception.hands)
    try:
        assert detector.detect(rgb, 1.0) is not None
        # MediaPipe's graph fails on an empty image and, left alone, fails every frame after it
        for i, bad in enumerate((np.zeros((0, 0, 3), np.uint8), np.zeros((480, 640), np.uint8))):
            with pytest.raises(PerceptionError):
                detector.detect(bad, 2.0 + i)
        hand = detector.detect(rgb, 4.0)
        assert hand is not None
        assert np.max(np.abs(hand.keypoints - gt.keypoints_px)) < 12.0
    finally:
        detector.close()
