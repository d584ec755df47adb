"""Hand keypoints, the palm plane and the offered palm (SPEC 4, thesis section 2.1.2).

MediaPipe's HandLandmarker (Tasks API, video mode) gives 21 keypoints in pixels, 21 "world"
landmarks (metres, centred on the hand, with the camera's axis orientation: x right, y down, z
away from the camera) and a handedness label. The palm normal is the least-squares plane normal
of the palm landmarks, so it is already expressed in the camera optical frame. Convention used
everywhere in this package: the palm normal points OUT OF THE PALM, the side an object lies on.
Its sign comes from the hand's anatomy, never from the camera: for a right hand, (index knuckle
- wrist) x (pinky knuckle - wrist) points out of the palm, for a left hand into it, so the
handedness label and that cross product say which side of the hand the camera sees. An offered
palm (``judge_offer``) shows the camera its palm, roughly facing it, with the fingers open;
only such a hand counts for hand_seen, hand_lost and the rest of the chain (``HandTracker``).

Depth planes are another matter: a surface fitted in the depth image is one the camera sees,
so its normal is turned towards the camera (``towards_camera``).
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
from handover.config import ExtractorConfig, HandsConfig, package_dir
from handover.fsm import Event, State
from handover.perception import EventOnce, PerceptionError

BUNDLES = {"full": "hand_landmarker.task", "lite": "hand_landmarker_lite.task"}  # set-up's, by landmark model
# Where a bundle is looked for under the package folder: an install space's models/
# (CMakeLists.txt installs them there), then the source tree's build/models/ (set-up builds them there).
BUNDLE_DIRS = ("models", "build/models")
WARM_UP_SIDE = 192  # [px] the blank warm-up frame: the palm detector's input size (any size would do)
WRIST, INDEX_KNUCKLE, PINKY_KNUCKLE = 0, 5, 17
FINGERS = ((8, 6), (12, 10), (16, 14), (20, 18))  # (tip, PIP joint) of index, middle, ring and pinky


@dataclass(frozen=True)
class Hand:
    """One detected hand: keypoints (21, 2) in pixels (u, v), world landmarks (21, 3) in metres,
    MediaPipe's handedness label ("Left", "Right"; "" when it gave none) and its score."""

    keypoints: np.ndarray
    world: np.ndarray
    handedness: str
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
    """A depth plane's normal flipped, if needed, to point at the camera (negative optical z):
    the camera sees that side of the surface. Never for landmark normals (``palm_normal``)."""
    n = np.asarray(normal, dtype=float)
    return -n if n[2] > 0 else n


def palm_side_normal(world: np.ndarray, handedness: str, mirrored: bool) -> np.ndarray:
    """The unit normal of the palm's rigid triangle (wrist, index and pinky knuckles) pointing
    out of the palm: (index knuckle - wrist) x (pinky knuckle - wrist) points out of a right
    palm and into a left one. ``mirrored``: the labels are those of a mirrored image (a "Left"
    is a right hand). PerceptionError without a Left/Right label or with a degenerate triangle."""
    if handedness not in ("Left", "Right"):
        raise PerceptionError(f"handedness {handedness!r}: the palm side is unknown")
    w = np.asarray(world, dtype=float)
    chirality = np.cross(w[INDEX_KNUCKLE] - w[WRIST], w[PINKY_KNUCKLE] - w[WRIST])
    norm = np.linalg.norm(chirality)
    if not norm > 1e-9:
        raise PerceptionError("the wrist and the index and pinky knuckles are in line: the palm side is unknown")
    return chirality / norm if (handedness == "Right") != mirrored else -chirality / norm


def palm_normal(world: np.ndarray, landmarks: tuple[int, ...], handedness: str, mirrored: bool) -> np.ndarray:
    """SPEC 4's normal of the least-squares plane through the palm world landmarks, pointing out
    of the palm (on the side of ``palm_side_normal``)."""
    normal = fit_plane(np.asarray(world, dtype=float)[list(landmarks)])[1]
    return normal if normal @ palm_side_normal(world, handedness, mirrored) >= 0 else -normal


def open_fingers(world: np.ndarray, ratio: float) -> int:
    """How many of index..pinky are open: the tip at least ``ratio`` times as far from the
    wrist as the finger's PIP joint (a curled finger brings its tip back towards the palm)."""
    w = np.asarray(world, dtype=float)
    reach = np.linalg.norm(w - w[WRIST], axis=1)
    return sum(int(reach[tip] >= ratio * reach[pip]) for tip, pip in FINGERS)


@dataclass(frozen=True)
class Offer:
    """The evidence on one hand: the palm normal (``palm_normal``, camera frame), whether the
    palm (not the back) faces the camera, the angle between the palm triangle's normal and the
    direction to the camera (optical -z) [deg], the open fingers, and why it is no offered palm
    (None: it is one)."""

    normal: np.ndarray | None
    palm_side: bool
    facing: float
    fingers: int
    refusal: str | None

    @property
    def offered(self) -> bool:
        return self.refusal is None


def judge_offer(hand: Hand, cfg: HandsConfig) -> Offer:
    """An offered palm: the palm side towards the camera (handedness and the palm triangle's
    normal, ``palm_side_normal``: the plane of all palm landmarks takes in the thumb, which
    turns it on a grasping hand), at most ``max_facing_angle`` from facing it, and
    ``min_open_fingers`` open fingers. ``Offer.normal`` is SPEC 4's plane normal."""
    fingers = open_fingers(hand.world, cfg.finger_open_ratio)
    try:
        side = palm_side_normal(hand.world, hand.handedness, cfg.mirrored_labels)
    except PerceptionError as exc:
        return Offer(None, False, math.nan, fingers, str(exc))
    normal = palm_normal(hand.world, cfg.palm_landmarks, hand.handedness, cfg.mirrored_labels)
    facing = float(np.degrees(np.arccos(np.clip(-side[2], -1.0, 1.0))))
    palm_side = facing < 90.0
    refusal = None
    if not palm_side:
        which = "right" if (hand.handedness == "Right") != cfg.mirrored_labels else "left"
        refusal = f"the back of a {which} hand faces the camera ({facing:.0f} deg): no offered palm"
    elif fingers < cfg.min_open_fingers:
        refusal = f"{fingers} fingers open, fewer than {cfg.min_open_fingers}: no offered palm"
    elif facing > cfg.max_facing_angle:
        limit = cfg.max_facing_angle
        refusal = f"the palm turned {facing:.0f} deg from the camera, more than {limit:.0f}: no offered palm"
    return Offer(normal, palm_side, facing, fingers, refusal)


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


def keypoint_depths(depth: np.ndarray, keypoints: np.ndarray, cfg: ExtractorConfig) -> np.ndarray:
    """The depth under each keypoint inside the image and within (min_depth, max_depth) [m]."""
    kps = np.asarray(keypoints, dtype=float)
    h, w = depth.shape
    ok = np.all(np.isfinite(kps), axis=1)
    uv = np.zeros((len(kps), 2), dtype=int)
    uv[ok] = np.floor(kps[ok]).astype(int)
    ok &= (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    z = np.asarray(depth, dtype=float)[uv[ok, 1], uv[ok, 0]]
    return z[np.isfinite(z) & (z > cfg.min_depth) & (z < cfg.max_depth)]


def hand_depth(depth: np.ndarray, keypoints: np.ndarray, cfg: ExtractorConfig) -> tuple[float, float, float]:
    """The hand's depth from all its keypoints: (median, nearest, farthest) of the hand's group [m].

    The sorted keypoint depths are cut into groups wherever they jump by more than
    ``depth_split``; the hand is the largest group. A frame where more than
    ``max_stray_keypoints`` keypoints fall outside it is refused (PerceptionError): the
    keypoints, placed on the colour image, read what lies behind the hand, as when the depth
    lags the colour of a moving hand or the hand is at the edge of a hole in the depth. Fewer
    than ``min_depth_keypoints`` valid depths are refused too.
    """
    z = np.sort(keypoint_depths(depth, keypoints, cfg))
    if len(z) < cfg.min_depth_keypoints:
        raise PerceptionError(f"{len(z)} keypoints with valid depth, fewer than {cfg.min_depth_keypoints}")
    groups = np.split(z, np.flatnonzero(np.diff(z) > cfg.depth_split) + 1)
    hand = max(groups, key=len)
    strays = len(z) - len(hand)
    if strays > cfg.max_stray_keypoints:
        far = ", ".join(f"{len(g)} at {np.median(g):.2f} m" for g in groups if g is not hand)
        raise PerceptionError(
            f"keypoint depths split: {len(hand)} at {np.median(hand):.2f} m, {far} "
            f"(depth lagging the colour, or behind the hand); frame skipped"
        )
    return float(np.median(hand)), float(hand[0]), float(hand[-1])


def hand_position(depth: np.ndarray, intr: Intrinsics, keypoints: np.ndarray, cfg: ExtractorConfig) -> np.ndarray:
    """SPEC 4: the pixel midway between the knuckle keypoints lifted with thesis eq. 2.1.

    Its depth is the pixel's own when it lies within the depth range of the hand's keypoints
    (``hand_depth``, which refuses a frame whose keypoints read two surfaces); otherwise (no
    depth there, or a gap between the knuckles that shows the wall behind) the keypoints'
    median stands in.
    """
    uv = np.asarray(keypoints, dtype=float)[list(cfg.knuckles)].mean(axis=0)
    if not np.all(np.isfinite(uv)) or not intr.contains(uv):
        raise PerceptionError(f"knuckle midpoint {uv.round(1).tolist()} is outside the image")
    median, near, far = hand_depth(depth, keypoints, cfg)
    z = float(depth[int(uv[1]), int(uv[0])])
    if not (np.isfinite(z) and near <= z <= far):
        z = median
    return intr.deproject(uv[0], uv[1], z)


def depth_scale(keypoints: np.ndarray, world: np.ndarray, z: float, intr: Intrinsics) -> float:
    """How many times larger the hand is at depth ``z`` than MediaPipe's metric landmarks make
    it: the keypoints' RMS spread in pixels, times z / f, over the landmarks' spread across the
    image plane (their x, y). About 1 when z is the hand's depth; a depth read on the wall
    behind makes the hand as many times larger as the wall is farther."""
    kps = np.asarray(keypoints, dtype=float)
    xy = np.asarray(world, dtype=float)[:, :2]
    pixels = np.sqrt(np.mean(np.sum((kps - kps.mean(axis=0)) ** 2, axis=1)))
    metres = np.sqrt(np.mean(np.sum((xy - xy.mean(axis=0)) ** 2, axis=1)))
    return float(pixels * z / (0.5 * (intr.fx + intr.fy)) / metres) if metres > 0 else math.inf


def hand_frame(position: np.ndarray, normal: np.ndarray, keypoints: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """The /hand_pose frame (camera frame, 4x4): origin at the hand position, z the palm normal
    (out of the palm), x from the wrist towards the middle finger's knuckle."""
    z_axis = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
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
    """The palm normal averaged over the last ``window`` seconds (SPEC 4's 100 frames at 30 Hz),
    renormalised. The normals are taken as given (an offered palm's all face the camera); a
    stamp earlier than the last (a bag that loops) starts the average afresh."""

    def __init__(self, window: float) -> None:
        self.window = window
        self._normals: deque[tuple[float, np.ndarray]] = deque()

    def add(self, normal: np.ndarray, stamp: float) -> np.ndarray:
        n = np.asarray(normal, dtype=float)
        if self._normals and stamp < self._normals[-1][0]:
            self.reset()
        self._normals.append((stamp, n / np.linalg.norm(n)))
        while stamp - self._normals[0][0] > self.window:
            self._normals.popleft()
        mean = np.mean([v for _, v in self._normals], axis=0)
        norm = np.linalg.norm(mean)
        return mean / norm if norm > 1e-9 else self._normals[-1][1]

    def reset(self) -> None:
        self._normals.clear()


class HandPresence:
    """hand_seen / hand_lost (SPEC 4): seen when a hand is found while IDLE; lost once none has
    been found for ``lost_after`` s (SPEC 4's 20 frames at 30 Hz) while NO_OBJECT or TRACKING,
    whatever the frame rate; each sent once per state (``state_changed`` re-arms), again every
    ``repeat`` s while the state stays. Time going back (a bag that loops) restarts the wait."""

    def __init__(self, lost_after: float, repeat: float = math.inf) -> None:
        self.lost_after = lost_after
        self.last_found: float | None = None
        self.once = EventOnce(repeat)

    def update(self, found: bool, state: State | None, now: float) -> Event | None:
        if found or self.last_found is None or now < self.last_found:
            self.last_found = now
        event = None
        if found and state is State.IDLE:
            event = Event.HAND_SEEN
        elif self.absent(now) and state in (State.NO_OBJECT, State.TRACKING):
            event = Event.HAND_LOST
        return event if event is not None and self.once(event, now) else None

    def absent(self, now: float) -> bool:
        """No hand found for ``lost_after`` s up to ``now``."""
        return self.last_found is not None and now - self.last_found >= self.lost_after

    def state_changed(self) -> None:
        self.once.state_changed()


def model_path(cfg: HandsConfig) -> Path:
    """The HandLandmarker bundle: ``model_path`` if set, else set-up's bundle for ``landmarks``
    in the first of BUNDLE_DIRS holding it (the last when none does: the error then names
    where set-up puts it)."""
    if cfg.model_path:
        return Path(cfg.model_path)
    if cfg.landmarks not in BUNDLES:
        raise ValueError(f"perception.hands.landmarks {cfg.landmarks!r} is not one of {sorted(BUNDLES)}")
    places = [package_dir() / d / BUNDLES[cfg.landmarks] for d in BUNDLE_DIRS]
    return next((p for p in places if p.is_file()), places[-1])


class MediaPipeHandDetector:
    """MediaPipe Tasks HandLandmarker in VIDEO (tracking) mode.

    Video mode needs strictly increasing timestamps; a bag that loops or a clock that goes back
    would make it raise, so the landmarker is recreated (tracking restarts) when time goes back.
    An image MediaPipe fails on (an empty one, say) leaves its graph failing every later frame,
    so after any failure the landmarker is dropped and the next frame starts a fresh one.
    """

    def __init__(self, cfg: HandsConfig) -> None:
        path = model_path(cfg)
        if not path.is_file():
            raise FileNotFoundError(
                f"HandLandmarker bundle {path} missing: run scripts/setup.sh, or set perception.hands.model_path"
            )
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
        label = result.handedness[0][0] if result.handedness else None
        return Hand(kps, world, label.category_name if label else "", float(label.score) if label else 1.0)

    def close(self) -> None:
        if self._landmarker is not None:
            landmarker, self._landmarker = self._landmarker, None
            # a graph that failed on a frame raises that failure again on close: it is gone anyway
            with contextlib.suppress(RuntimeError, ValueError):
                landmarker.close()
