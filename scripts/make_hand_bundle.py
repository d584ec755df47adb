"""Build the MediaPipe HandLandmarker ``.task`` bundles from the mediapipe 0.10.21 wheel.

Current mediapipe releases ship no models; the 0.10.21 wheel carries the palm detector and the
full and lite hand landmark models. An uncompressed zip with the names the Tasks API expects is
a valid bundle. Both bundles take the full palm detector (the lite one lacks the metadata the
Tasks API needs); ``hand_landmarker.task`` the full landmark model, ``hand_landmarker_lite.task``
the lite one (``perception.hands.landmarks``).
usage: make_hand_bundle.py WHEEL OUT_DIR
"""

import sys
import zipfile
from pathlib import Path

DETECTOR = "mediapipe/modules/palm_detection/palm_detection_full.tflite"
BUNDLES = {
    "hand_landmarker.task": "mediapipe/modules/hand_landmark/hand_landmark_full.tflite",
    "hand_landmarker_lite.task": "mediapipe/modules/hand_landmark/hand_landmark_lite.tflite",
}


def main(wheel: str, out_dir: str) -> None:
    with zipfile.ZipFile(wheel) as src:
        for name, landmarks in BUNDLES.items():
            target = Path(out_dir) / name
            tmp = target.with_suffix(".tmp")
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as dst:
                dst.writestr("hand_detector.tflite", src.read(DETECTOR))
                dst.writestr("hand_landmarks_detector.tflite", src.read(landmarks))
            tmp.replace(target)


if __name__ == "__main__":
    main(*sys.argv[1:3])
