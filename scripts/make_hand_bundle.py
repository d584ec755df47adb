"""Build the MediaPipe HandLandmarker ``.task`` bundle from the mediapipe 0.10.21 wheel.

Current mediapipe releases ship no models; the 0.10.21 wheel carries the full palm detector
and hand landmark models. An uncompressed zip with the names the Tasks API expects is a valid
bundle (the lite palm model lacks the metadata the Tasks API needs).
usage: make_hand_bundle.py WHEEL OUT.task
"""

import sys
import zipfile
from pathlib import Path

MEMBERS = {
    "mediapipe/modules/palm_detection/palm_detection_full.tflite": "hand_detector.tflite",
    "mediapipe/modules/hand_landmark/hand_landmark_full.tflite": "hand_landmarks_detector.tflite",
}


def main(wheel: str, out: str) -> None:
    target = Path(out)
    tmp = target.with_suffix(".tmp")
    with zipfile.ZipFile(wheel) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as dst:
        for member, name in MEMBERS.items():
            dst.writestr(name, src.read(member))
    tmp.replace(target)


if __name__ == "__main__":
    main(*sys.argv[1:3])
