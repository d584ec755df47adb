"""Fault models for the fault-injection suite (issue 8), ROS-free.

A :class:`FaultInjector` sits between the camera and the graph: it gets every camera frame
(colour, depth, what camera_info and TF will say) and returns the frames to send on, perhaps
none, perhaps several at once, perhaps damaged. The faults are those a handover next to a
person meets: cables that drop, bursts and reordering on a loaded machine, bad depth over the
hand, wrong encodings, a camera_info of another size, a camera transform that jumps or stops,
a second hand, the hand leaving the view. Each fault is active for ``faults.duration`` from an
onset (the node starts it when /state first becomes ``faults.onset_state``, so it hits the arm
while it moves). :class:`FlakyPlanner` fails or delays plans on purpose (test-only settings).

The hand region needs no ground truth: the desk is a plane, and a plane's inverse depth is
affine in the pixel coordinates (1/Z = a u + b v + c), so a robust fit on one frame gives the
desk's depth everywhere, and what stands ``hand_margin`` above it is hand (or object).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import cv2
import numpy as np

from handover.config import FaultsConfig
from handover.motion.planner import MotionPlanner, PlanningError
from handover.motion.timing import Trajectory

# Faults on the frame stream (what arrives, and when).
STREAM_FAULTS = ("dropout", "burst", "reorder")
# Faults on the content of a frame.
IMAGE_FAULTS = ("depth_nan", "depth_zero", "depth_saturated", "encoding", "info_size", "second_hand", "hand_leaves")
# Faults on the camera's transform (published per frame by the filter node while one is active).
TF_FAULTS = ("tf_jump", "tf_gap")
FAULTS = STREAM_FAULTS + IMAGE_FAULTS + TF_FAULTS


@dataclasses.dataclass
class Frame:
    """One camera frame as the filter passes it on."""

    stamp: float  # [s] header stamp of colour, depth and camera_info
    rgb: np.ndarray  # HxWx3 uint8
    depth: np.ndarray  # HxW float32 [m], 0 = missing (NaN only when a fault writes it)
    colour_encoding: str = "rgb8"  # the label the colour image is sent with
    depth_encoding: str = "32FC1"  # the label the depth image is sent with
    info_scale: float = 1.0  # camera_info width, height and K multiplied by this
    camera_offset: tuple[float, ...] = (0.0, 0.0, 0.0)  # [m] added to the camera_link translation
    tf: bool = True  # the camera transform is sent with this frame


class FaultInjector:
    """Applies the configured faults to a stream of frames (see the module docstring)."""

    def __init__(self, cfg: FaultsConfig, active: Sequence[str] | None = None):
        self.cfg = cfg
        self.active = tuple(cfg.active if active is None else active)
        unknown = set(self.active) - set(FAULTS)
        if unknown:
            raise ValueError(f"unknown faults {sorted(unknown)}; known: {', '.join(FAULTS)}")
        self.onset: float | None = None
        self.rng = np.random.default_rng(cfg.seed)
        self._held: list[Frame] = []
        self._desk: np.ndarray | None = None  # (a, b, c) of the desk's inverse depth

    @property
    def tf_faults(self) -> bool:
        """Whether the camera transform must go out per frame (instead of once, static)."""
        return any(f in TF_FAULTS for f in self.active)

    def begin(self, t: float) -> None:
        """Start the faults ``onset_delay`` after ``t`` (the first call counts)."""
        if self.onset is None:
            self.onset = t + self.cfg.onset_delay

    def on(self, t: float) -> bool:
        """Whether the faults are active at stamp ``t``."""
        return self.onset is not None and self.onset <= t < self.onset + self.cfg.duration

    def push(self, frame: Frame) -> list[Frame]:
        """The frames to send, in order, after ``frame`` arrived."""
        if not self.active:
            return [frame]
        if not self.cfg.onset_state:
            self.begin(frame.stamp)
        if not self.on(frame.stamp):
            out, self._held = self._held, []  # a burst or a reorder window ends with the fault
            return [*out, frame]
        frame = self.damage(frame)
        if "dropout" in self.active:
            return []
        if "burst" in self.active:
            self._held.append(frame)
            if frame.stamp - self._held[0].stamp < self.cfg.burst_hold:
                return []
            out, self._held = self._held, []
            return out
        if "reorder" in self.active:
            self._held.append(frame)
            if len(self._held) < self.cfg.reorder_window:
                return []
            order = self.rng.permutation(len(self._held))
            if np.all(order == np.arange(len(order))):
                order = order[::-1]
            out, self._held = [self._held[i] for i in order], []
            return out
        return [frame]

    def damage(self, frame: Frame) -> Frame:
        """The frame with the active content and TF faults applied (a copy)."""
        f = dataclasses.replace(frame, rgb=frame.rgb.copy(), depth=frame.depth.astype(np.float32, copy=True))
        needs_region = {"depth_nan", "depth_zero", "depth_saturated", "second_hand", "hand_leaves"}
        mask = self.hand_region(frame.depth) if needs_region & set(self.active) else None
        if "second_hand" in self.active:
            self._second_hand(f, mask)
        if "hand_leaves" in self.active:
            self._erase(f, mask)
        for name, value in (("depth_nan", np.nan), ("depth_zero", 0.0), ("depth_saturated", self.cfg.saturated_depth)):
            if name in self.active:
                f.depth[mask] = value
        if "encoding" in self.active:
            f.colour_encoding, f.depth_encoding = self.cfg.wrong_colour_encoding, self.cfg.wrong_depth_encoding
        if "info_size" in self.active:
            f.info_scale = self.cfg.info_scale
        if "tf_jump" in self.active:
            f.camera_offset = tuple(self.cfg.tf_jump)
        if "tf_gap" in self.active:
            f.tf = False
        return f

    # -- the hand region -------------------------------------------------------------------
    def desk_depth(self, depth: np.ndarray) -> np.ndarray:
        """The desk plane's depth [m] at every pixel, fitted once (the camera does not move)."""
        h, w = depth.shape
        if self._desk is None:
            v, u = np.mgrid[0:h:4, 0:w:4]
            z = depth[::4, ::4]
            ok = np.isfinite(z) & (z > 0)
            a = np.column_stack((u[ok], v[ok], np.ones(ok.sum()))).astype(float)
            b = 1.0 / z[ok].astype(float)
            keep = np.ones(len(b), bool)
            for _ in range(4):  # trimmed least squares: the hand is the minority above the plane
                coef = np.linalg.lstsq(a[keep], b[keep], rcond=None)[0]
                r = b - a @ coef
                mad = np.median(np.abs(r[keep] - np.median(r[keep]))) + 1e-12
                keep = np.abs(r) < 3.0 * 1.4826 * mad
            self._desk = coef
        v, u = np.mgrid[0:h, 0:w]
        inverse = self._desk[0] * u + self._desk[1] * v + self._desk[2]
        return (1.0 / np.maximum(inverse, 1e-6)).astype(np.float32)

    def hand_region(self, depth: np.ndarray) -> np.ndarray:
        """Pixels that stand ``hand_margin`` above the desk (hand and object), grown by
        ``hand_dilate``. The margin grows with the desk's distance squared, as depth noise does,
        and an opening drops the speckles that are left."""
        desk = self.desk_depth(depth)
        clean = np.nan_to_num(depth, nan=0.0, posinf=0.0)
        near = (clean > 0) & (clean < desk - self.cfg.hand_margin * np.maximum(1.0, desk * desk))
        near = cv2.morphologyEx(near.astype(np.uint8), cv2.MORPH_OPEN, np.ones((5, 5), np.uint8))
        size = 2 * self.cfg.hand_dilate + 1
        return cv2.dilate(near, np.ones((size, size), np.uint8)).astype(bool)

    def _second_hand(self, f: Frame, mask: np.ndarray) -> None:
        """Paste the hand region (photo and depth) ``second_hand_offset`` pixels away."""
        h, w = mask.shape
        du, dv = self.cfg.second_hand_offset
        shift = np.float32([[1, 0, du], [0, 1, dv]])
        moved = cv2.warpAffine(mask.astype(np.uint8), shift, (w, h), flags=cv2.INTER_NEAREST).astype(bool)
        f.rgb[moved] = cv2.warpAffine(f.rgb, shift, (w, h), flags=cv2.INTER_NEAREST)[moved]
        f.depth[moved] = cv2.warpAffine(f.depth, shift, (w, h), flags=cv2.INTER_NEAREST)[moved]

    def _erase(self, f: Frame, mask: np.ndarray) -> None:
        """The hand gone: desk depth under it, and the colour of the desk around it."""
        ring = cv2.dilate(mask.astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool) & ~mask
        colour = np.median(f.rgb[ring], axis=0) if ring.any() else np.median(f.rgb.reshape(-1, 3), axis=0)
        f.rgb[mask] = colour.astype(np.uint8)
        f.depth[mask] = self.desk_depth(f.depth)[mask]


class FlakyPlanner:
    """TEST ONLY: a MotionPlanner whose plans fail (``faults.planner_failure_rate``) or take
    ``faults.planner_delay`` longer, as a planner that times out would. Stops never fail."""

    def __init__(self, planner: MotionPlanner, cfg: FaultsConfig, sleep: Callable[[float], None] = time.sleep):
        self.planner, self.cfg, self.sleep = planner, cfg, sleep
        self.robot, self.limits = planner.robot, planner.limits
        self.rng = np.random.default_rng(cfg.seed)

    def stop(self, q: np.ndarray, v: np.ndarray) -> Trajectory:
        return self.planner.stop(q, v)

    def to_pose(self, q: np.ndarray, v: np.ndarray, target: np.ndarray) -> Trajectory:
        self._maybe_fail()
        return self.planner.to_pose(q, v, target)

    def to_joints(
        self, q: np.ndarray, v: np.ndarray, goal: np.ndarray, keepout: np.ndarray | None = None
    ) -> Trajectory:
        self._maybe_fail()
        return self.planner.to_joints(q, v, goal, keepout)

    def _maybe_fail(self) -> None:
        if self.cfg.planner_delay > 0:
            self.sleep(self.cfg.planner_delay)
        if self.rng.random() < self.cfg.planner_failure_rate:
            raise PlanningError("injected planner failure (faults.planner_failure_rate)")


def wants_flaky_planner(cfg: FaultsConfig) -> bool:
    """Whether the test-only planner faults are switched on."""
    return cfg.planner_failure_rate > 0 or cfg.planner_delay > 0
