"""Hand keypoints and the palm plane (SPEC 4, thesis section 2.1.2).

MediaPipe's HandLandmarker (Tasks API, video mode) gives 21 keypoints in pixels and 21
"world" landmarks: metres, centred on the hand, with the camera's axis orientation (x right,
y down, z away from the camera). The palm normal is the least-squares plane normal of the
palm landmarks, so it is already expressed in the camera optical frame. Convention used
everywhere in this package: the palm normal points from the palm TOWARDS the camera
(negative z in the optical frame), i.e. "up" from an open palm seen from above, the side the
object stands on.
"""

from __future__ import annotations

import contextlib
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import open3d as o3d  # at import, not on the first frame: it takes ~1 s under load

from handover.camera import Intrinsics
from handover.config import PACKAGE_ROOT, ExtractorConfig, HandsConfig
from handover.fsm import Event, State
from handover.perception import EventOnce, PerceptionError

DEFAULT_MODEL = PACKAGE_ROOT / "build" / "models" / "hand_landmarker.task"
WARM_UP_SIDE = 192  # [px] the blank warm-up frame: the palm detector's input size (any size would do)


@dataclass(frozen=True)
class Hand:
    """One detected hand: keypoints (21, 2) in pixels (u, v), world landmarks (21, 3) in metres."""

    keypoints: np.ndarray
    world: np.ndarray
    score: float


class HandDetector(Protocol):
    """What the mediapipe node needs from a detector; ``stamp`` is the image time [s]."""

    def detect(self, rgb: np.ndarray, stamp: float) -> Hand | None: ...

    def close(self) -> None: ...


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane through (N, 3) points: (centroid, unit normal), the normal's sign
    unspecified (the smallest singular vector)."""
    pts = np.asarray(points, dtype=float)
    centroid = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centroid, full_matrices=False)
    return centroid, vt[-1] / np.linalg.norm(vt[-1])


def towards_camera(normal: np.ndarray) -> np.ndarray:
    """The normal flipped, if needed, to point at the camera (negative optical z)."""
    n = np.asarray(normal, dtype=float)
    return -n if n[2] > 0 else n


def palm_normal(world: np.ndarray, landmarks: tuple[int, ...]) -> np.ndarray:
    """SPEC 4: normal of the least-squares plane through the palm world landmarks, towards the camera."""
    return towards_camera(fit_plane(np.asarray(world)[list(landmarks)])[1])


def _ransac_plane(
    points: np.ndarray, threshold: float, iterations: int, min_inliers: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """Open3D RANSAC plane, refitted by least squares on its inliers; None with too few."""
    if len(points) < max(min_inliers, 3):
        return None
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d.utility.random.seed(0)  # the same frame gives the same plane
    _, inliers = cloud.segment_plane(threshold, 3, iterations)
    if len(inliers) < min_inliers:
        return None
    centroid, normal = fit_plane(points[np.asarray(inliers)])
    return centroid, towards_camera(normal)


def palm_plane_from_depth(
    points: np.ndarray, threshold: float, iterations: int, min_inliers: int, rounds: int, lower_share: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The lowest dominant plane of a depth cloud around the palm: (point, normal towards the
    camera), or None with too few inliers.

    RANSAC's best plane is not always the palm: on the scene's Jenga frames a plane slanted
    15 deg across the palm and the block's top gathered about as many inliers as the palm
    itself (the box then came out 25 cm wide). The palm is the lowest surface under its
    keypoints, so while ``min_inliers`` points lie more than ``threshold`` below the plane,
    RANSAC runs on those points alone and the plane is refitted on every point near the result
    (at most ``rounds`` fits), if that lower plane holds ``lower_share`` of the last one's
    inliers (a real palm is curved: a patch of its rim is no surface under the plane).
    MediaPipe's normal comes from the colour image alone and is off by tens of degrees on a
    flat photo; a height threshold of millimetres needs the depth's own plane.
    """
    pts = np.asarray(points, dtype=float)
    best = _ransac_plane(pts, threshold, iterations, min_inliers)
    for _ in range(rounds - 1):
        if best is None:
            break
        below = pts[(pts - best[0]) @ best[1] < -threshold]
        lower = _ransac_plane(below, threshold, iterations, min_inliers)
        if lower is None:
            break
        near = np.abs((pts - lower[0]) @ lower[1]) < threshold
        if near.sum() < lower_share * np.count_nonzero(np.abs((pts - best[0]) @ best[1]) < threshold):
            break  # a patch of a curved real palm, not a surface under the plane
        centroid, normal = fit_plane(pts[near])
        best = centroid, towards_camera(normal)
    return best


def hand_position(depth: np.ndarray, intr: Intrinsics, keypoints: np.ndarray, cfg: ExtractorConfig) -> np.ndarray:
    """SPEC 4: the pixel midway between the knuckle keypoints lifted with thesis eq. 2.1.

    Where the depth there is missing (0, NaN, out of range) the median of the valid pixels in a
    ``depth_window`` square stands in: the original took the maximum, which picks the desk
    behind the hand at an edge.
    """
    uv = np.asarray(keypoints, dtype=float)[list(cfg.knuckles)].mean(axis=0)
    if not np.all(np.isfinite(uv)) or not intr.contains(uv):
        raise PerceptionError(f"knuckle midpoint {uv.round(1).tolist()} is outside the image")
    u, v = int(uv[0]), int(uv[1])
    half = cfg.depth_window // 2
    window = depth[max(v - half, 0) : v + half + 1, max(u - half, 0) : u + half + 1]
    ok = np.isfinite(window) & (window > cfg.min_depth) & (window < cfg.max_depth)
    z = depth[v, u]
    if not (np.isfinite(z) and cfg.min_depth < z < cfg.max_depth):
        if not ok.any():
            raise PerceptionError(f"no valid depth within {cfg.depth_window} px of the knuckles")
        z = float(np.median(window[ok]))
    return intr.deproject(uv[0], uv[1], z)


def hand_frame(position: np.ndarray, normal: np.ndarray, keypoints: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """The /hand_pose frame (camera frame, 4x4): origin at the hand position, z the palm normal
    (towards the camera), x from the wrist towards the middle finger's knuckle."""
    z_axis = towards_camera(normal / np.linalg.norm(normal))
    kps = np.asarray(keypoints, dtype=float)
    ends = intr.deproject(kps[[0, 9], 0], kps[[0, 9], 1], position[2])
    x_axis = ends[1] - ends[0]
    x_axis -= x_axis.dot(z_axis) * z_axis
    if np.linalg.norm(x_axis) < 1e-9:
        x_axis = np.cross(z_axis, [0.0, 1.0, 0.0] if abs(z_axis[0]) > 0.9 else [1.0, 0.0, 0.0])
    x_axis /= np.linalg.norm(x_axis)
    m = np.eye(4)
    m[:3, :3] = np.column_stack((x_axis, np.cross(z_axis, x_axis), z_axis))
    m[:3, 3] = position
    return m


class PalmNormalAverage:
    """The palm normal averaged over the last ``window`` frames (SPEC 4), renormalised."""

    def __init__(self, window: int) -> None:
        self._normals: deque[np.ndarray] = deque(maxlen=window)

    def add(self, normal: np.ndarray) -> np.ndarray:
        self._normals.append(towards_camera(normal))
        mean = np.mean(self._normals, axis=0)
        return mean / np.linalg.norm(mean)

    def reset(self) -> None:
        self._normals.clear()


class HandPresence:
    """hand_seen / hand_lost (SPEC 4): seen when a hand is found while IDLE; lost after
    ``lost_frames`` consecutive frames without one while NO_OBJECT or TRACKING; each sent once
    per state (``state_changed`` re-arms), again every ``repeat`` s while the state stays."""

    def __init__(self, lost_frames: int, repeat: float = math.inf) -> None:
        self.lost_frames = lost_frames
        self.misses = 0
        self.once = EventOnce(repeat)

    def update(self, found: bool, state: State | None, now: float) -> Event | None:
        self.misses = 0 if found else self.misses + 1
        event = None
        if found and state is State.IDLE:
            event = Event.HAND_SEEN
        elif not found and self.misses >= self.lost_frames and state in (State.NO_OBJECT, State.TRACKING):
            event = Event.HAND_LOST
        return event if event is not None and self.once(event, now) else None

    def state_changed(self) -> None:
        self.once.state_changed()


def model_path(configured: str) -> Path:
    """The HandLandmarker bundle: the configured path, or the one set-up builds under build/models/."""
    return Path(configured) if configured else DEFAULT_MODEL


class MediaPipeHandDetector:
    """MediaPipe Tasks HandLandmarker in VIDEO (tracking) mode.

    Video mode needs strictly increasing timestamps; a bag that loops or a clock that goes back
    would make it raise, so the landmarker is recreated (tracking restarts) when time goes back.
    An image MediaPipe fails on (an empty one, say) leaves its graph failing every later frame,
    so after any failure the landmarker is dropped and the next frame starts a fresh one.
    """

    def __init__(self, cfg: HandsConfig) -> None:
        path = model_path(cfg.model_path)
        if not path.is_file():
            raise FileNotFoundError(f"HandLandmarker bundle {path} missing (run scripts/setup.sh)")
        self._cfg = cfg
        self._path = path
        self._landmarker = None
        self._last_ms: int | None = None

    def _create(self):
        from mediapipe.tasks.python import BaseOptions, vision

        options = vision.HandLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=str(self._path)),
            running_mode=vision.RunningMode.VIDEO,
            num_hands=self._cfg.num_hands,
            min_hand_detection_confidence=self._cfg.min_detection_confidence,
            min_hand_presence_confidence=self._cfg.min_presence_confidence,
            min_tracking_confidence=self._cfg.min_tracking_confidence,
        )
        return vision.HandLandmarker.create_from_options(options)

    def warm_up(self) -> None:
        """Load the model and run it once on a blank frame (stamp 0, before any camera's): the
        first frame otherwise takes ~0.5 s (import, model load, XNNPACK set-up), and a node that
        does it on its first camera frame loses a second of frames at 30 Hz."""
        self.detect(np.zeros((WARM_UP_SIDE, WARM_UP_SIDE, 3), dtype=np.uint8), 0.0)

    def detect(self, rgb: np.ndarray, stamp: float) -> Hand | None:
        import mediapipe as mp

        ms = int(round(stamp * 1000.0))
        if self._landmarker is None or (self._last_ms is not None and ms <= self._last_ms):
            self.close()
            self._landmarker = self._create()
        self._last_ms = ms
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.size == 0:
            raise PerceptionError(f"MediaPipe needs an HxWx3 image, got shape {rgb.shape}")
        image = mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(rgb, dtype=np.uint8))
        try:
            result = self._landmarker.detect_for_video(image, ms)
        except (RuntimeError, ValueError) as exc:
            self.close()
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise PerceptionError(f"MediaPipe failed on a {rgb.shape[1]}x{rgb.shape[0]} image ({reason})") from exc
        if not result.hand_landmarks:
            return None
        h, w = rgb.shape[:2]
        kps = np.array([(p.x * w, p.y * h) for p in result.hand_landmarks[0]])
        world = np.array([(p.x, p.y, p.z) for p in result.hand_world_landmarks[0]])
        score = result.handedness[0][0].score if result.handedness else 1.0
        return Hand(kps, world, float(score))

    def close(self) -> None:
        if self._landmarker is not None:
            landmarker, self._landmarker = self._landmarker, None
            # a graph that failed on a frame raises that failure again on close: it is gone anyway
            with contextlib.suppress(RuntimeError, ValueError):
                landmarker.close()
