"""``rosrun handover bench_perception``: the perception chain in-process on scene frames.

Runs MediaPipe, object extraction, the box and the target on frames of the synthetic scene (no
ROS transport: that adds the message hops on top) and prints, per stage, the median and p95
latency, then the accuracy against the scene's ground truth. The LAST line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from handover import config
from handover.perception import PerceptionError
from handover.perception.box import BoxScore, object_points, oriented_box
from handover.perception.hands import MediaPipeHandDetector, PalmNormalAverage, palm_normal
from handover.perception.segment import extract, make_segmenter
from handover.perception.target import grasp_target
from handover.scene import OBJECTS, Scene


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0))))


def _stats(values: list[float]) -> tuple[float, float]:
    return (float(np.median(values)), float(np.percentile(values, 95))) if values else (float("nan"),) * 2


def run(frames: int, stride: int, trajectory: str, profile: str, seed: int) -> dict[str, float]:
    cfg = config.load()
    p = cfg.perception
    segmenter = make_segmenter(p.segment)
    stages: dict[str, list[float]] = {"mediapipe": [], "extract": [], "box": [], "target": [], "total": []}
    centre_err, normal_err, depth_normal_err, extent_err = [], [], [], []
    resting = boxed = 0
    for obj in OBJECTS:
        scene = Scene(cfg, trajectory=trajectory, obj=obj, profile=profile, seed=seed)
        base_in_cam = np.linalg.inv(scene.camera_in_base)
        detector = MediaPipeHandDetector(p.hands)
        average = PalmNormalAverage(p.hands.normal_window)
        score = BoxScore(p.box)
        try:
            for i in range(0, min(frames * stride, scene.n_frames), stride):
                rgb, depth_mm, gt = scene.frame(i)
                resting += gt.resting
                t0 = time.perf_counter()
                hand = detector.detect(rgb, scene.stamp(i))
                t1 = time.perf_counter()
                stages["mediapipe"].append((t1 - t0) * 1e3)
                if hand is None:
                    continue
                normal = average.add(palm_normal(hand.world, p.hands.palm_landmarks))
                truth_normal = base_in_cam[:3, :3] @ gt.palm_normal
                normal_err.append(_angle_deg(normal, truth_normal))
                try:
                    depth = depth_mm.astype(np.float32) * 0.001
                    ex = extract(rgb, depth, hand.keypoints, normal, scene.intrinsics, p, segmenter)
                    t2 = time.perf_counter()
                    pts = object_points(ex.object_depth, scene.intrinsics, ex.hand_pose, p.extractor.cube_delta)
                    box = oriented_box(pts, ex.hand_pose, p.box)
                    score.update(box.volume, box.centre)
                    t3 = time.perf_counter()
                    grasp_target(scene.camera_in_base @ box.pose, box.size, p.target)
                    t4 = time.perf_counter()
                except PerceptionError:
                    score.update(0.0, None)
                    continue
                stages["extract"].append((t2 - t1) * 1e3)
                stages["box"].append((t3 - t2) * 1e3)
                stages["target"].append((t4 - t3) * 1e3)
                stages["total"].append((t3 - t0) * 1e3)
                boxed += gt.resting
                depth_normal_err.append(_angle_deg(ex.hand_pose[:3, 2], truth_normal))
                truth_centre = (base_in_cam @ gt.object_in_base)[:3, 3]
                centre_err.append(float(np.linalg.norm(box.centre - truth_centre)) * 100)
                if obj != "ball":
                    truth = np.sort(gt.object_size)[::-1]
                    extent_err.append(float(np.max(np.abs(box.size[:2] - truth[:2]))) * 100)
        finally:
            detector.close()
    for name, values in stages.items():
        med, p95 = _stats(values)
        print(f"{name:>10}: median {med:6.2f} ms  p95 {p95:6.2f} ms  ({len(values)} frames)")
    c_med, c_p95 = _stats(centre_err)
    e_med, e_p95 = _stats(extent_err)
    n_med, _ = _stats(normal_err)
    d_med, _ = _stats(depth_normal_err)
    lat_med, lat_p95 = _stats(stages["total"])
    print(f"centre error {c_med:.2f} / {c_p95:.2f} cm (median / p95)")
    print(f"extent error (marker, jenga) {e_med:.2f} / {e_p95:.2f} cm")
    print(f"palm normal error: /hand_plane {n_med:.1f} deg, depth-refined /hand_pose {d_med:.1f} deg (median)")
    return {
        "center_err_cm_median": c_med,
        "center_err_cm_p95": c_p95,
        "extent_err_cm_median": e_med,
        "extent_err_cm_p95": e_p95,
        "normal_err_deg_median": n_med,
        "hand_pose_normal_err_deg_median": d_med,
        "box_rate": boxed / resting if resting else float("nan"),
        "latency_ms_median": lat_med,
        "latency_ms_p95": lat_p95,
        "frames": len(stages["mediapipe"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120, help="frames per object")
    parser.add_argument("--stride", type=int, default=1, help="take every n-th scene frame")
    parser.add_argument("--trajectory", default="N")
    parser.add_argument("--profile", default="rest15")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    print(json.dumps(run(args.frames, args.stride, args.trajectory, args.profile, args.seed)))
