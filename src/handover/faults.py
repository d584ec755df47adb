"""Fault models for the fault-injection suite, ROS-free; a registry of named faults.

A :class:`FaultInjector` sits between the camera and the graph: it gets every camera frame
(colour, depth, what camera_info and TF will say) and returns the frames to send on, perhaps
none, perhaps several at once, perhaps damaged. The faults are those a handover next to a
person meets: cables that drop, bursts and reordering on a loaded machine, bad depth over the
hand, wrong encodings, a camera_info of another size, a camera transform that jumps or stops,
a second hand, the hand leaving the view. Each fault is active for ``faults.duration`` from an
onset (the node starts it when /state first becomes ``faults.onset_state``, so it hits the arm
while it moves). :class:`FlakyPlanner` fails or delays plans on purpose (test-only settings).

A new fault is one :class:`Fault` subclass registered with ``@fault("name")`` plus its settings
in ``FaultsConfig``: the injector, the fault-filter node, the fault table
(scripts/fault_table.sh, via :func:`table_cases`) and the graph test take the names from
:data:`REGISTRY`.

The hand region needs no ground truth: the desk is a plane, and a plane's inverse depth is
affine in the pixel coordinates (1/Z = a u + b v + c), so a robust fit on one frame gives the
desk's depth everywhere, and what stands ``hand_margin`` above it is hand (or object).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import cv2
import numpy as np

from handover.config import FaultsConfig
from handover.motion.planner import MotionPlanner, PlanningError
from handover.motion.timing import Limits, Trajectory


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


class Fault:
    """One injectable fault, registered under ``name`` by :func:`fault`.

    A content fault overrides :meth:`damage`; a stream fault overrides :meth:`send` (the first
    active one in registration order decides what goes out). Class attributes say what the
    injector must prepare: ``hand`` (damage gets the hand region), ``tf`` (the camera transform
    goes out per frame while the fault is configured), and ``table`` (the rows of
    scripts/fault_table.sh: extra rostest arguments after ``fault:=NAME``)."""

    name: ClassVar[str]
    hand: ClassVar[bool] = False
    tf: ClassVar[bool] = False
    table: ClassVar[tuple[str, ...]] = ("",)

    def __init__(self, injector: FaultInjector):
        self.injector, self.cfg = injector, injector.cfg

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        """Damage ``f`` (a copy of the frame) in place; ``hand`` is the hand region if asked for."""

    def send(self, frame: Frame, held: list[Frame]) -> list[Frame] | None:
        """The frames to send now, ``held`` being those held back so far (a stream fault appends
        to it what it keeps); None: not a stream fault."""
        return None


REGISTRY: dict[str, type[Fault]] = {}


def fault(name: str) -> Callable[[type[Fault]], type[Fault]]:
    """Class decorator: register a :class:`Fault` under ``name`` (the ``faults.active`` entry)."""

    def register(cls: type[Fault]) -> type[Fault]:
        if name in REGISTRY:
            raise ValueError(f"fault {name!r} registered twice")
        cls.name = name
        REGISTRY[name] = cls
        return cls

    return register


# -- faults on the frame stream: what arrives, and when ----------------------------------------
@fault("dropout")
class Dropout(Fault):
    """No frame at all (a cable that drops)."""

    table = ("duration:=0.2", "duration:=1.0", "duration:=3.0")

    def send(self, frame: Frame, held: list[Frame]) -> list[Frame]:
        return []


@fault("burst")
class Burst(Fault):
    """Frames held back ``burst_hold``, then sent at once (a loaded machine)."""

    def send(self, frame: Frame, held: list[Frame]) -> list[Frame]:
        held.append(frame)
        if frame.stamp - held[0].stamp < self.cfg.burst_hold:
            return []
        out = held[:]
        held.clear()
        return out


@fault("reorder")
class Reorder(Fault):
    """Frames shuffled within windows of ``reorder_window`` (never left in order)."""

    def send(self, frame: Frame, held: list[Frame]) -> list[Frame]:
        held.append(frame)
        if len(held) < self.cfg.reorder_window:
            return []
        order = self.injector.rng.permutation(len(held))
        if np.all(order == np.arange(len(order))):
            order = order[::-1]
        out = [held[i] for i in order]
        held.clear()
        return out


# -- faults on the content of a frame, applied in this order -----------------------------------
@fault("second_hand")
class SecondHand(Fault):
    """The hand region (photo and depth) pasted ``second_hand_offset`` pixels away."""

    hand = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        h, w = hand.shape
        du, dv = self.cfg.second_hand_offset
        shift = np.float32([[1, 0, du], [0, 1, dv]])
        moved = cv2.warpAffine(hand.astype(np.uint8), shift, (w, h), flags=cv2.INTER_NEAREST).astype(bool)
        f.rgb[moved] = cv2.warpAffine(f.rgb, shift, (w, h), flags=cv2.INTER_NEAREST)[moved]
        f.depth[moved] = cv2.warpAffine(f.depth, shift, (w, h), flags=cv2.INTER_NEAREST)[moved]


@fault("hand_leaves")
class HandLeaves(Fault):
    """The hand gone: desk depth under it, and the colour of the desk around it."""

    hand = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        ring = cv2.dilate(hand.astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool) & ~hand
        colour = np.median(f.rgb[ring], axis=0) if ring.any() else np.median(f.rgb.reshape(-1, 3), axis=0)
        f.rgb[hand] = colour.astype(np.uint8)
        f.depth[hand] = self.injector.desk_depth(f.depth)[hand]


@fault("depth_nan")
class DepthNan(Fault):
    """NaN depth over the hand."""

    hand = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.depth[hand] = np.nan


@fault("depth_zero")
class DepthZero(Fault):
    """Missing (0) depth over the hand."""

    hand = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.depth[hand] = 0.0


@fault("depth_saturated")
class DepthSaturated(Fault):
    """``saturated_depth`` over the hand (a 16UC1 sensor's 65535 mm)."""

    hand = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.depth[hand] = self.cfg.saturated_depth


@fault("encoding")
class Encoding(Fault):
    """The images labelled ``wrong_colour_encoding`` and ``wrong_depth_encoding``."""

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.colour_encoding, f.depth_encoding = self.cfg.wrong_colour_encoding, self.cfg.wrong_depth_encoding


@fault("info_size")
class InfoSize(Fault):
    """camera_info of an image ``info_scale`` times the size (the images unchanged)."""

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.info_scale = self.cfg.info_scale


@fault("tf_jump")
class TfJump(Fault):
    """The camera_link transform moved by ``tf_jump``."""

    tf = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.camera_offset = tuple(self.cfg.tf_jump)


@fault("tf_gap")
class TfGap(Fault):
    """No camera transform with the frame."""

    tf = True

    def damage(self, f: Frame, hand: np.ndarray | None) -> None:
        f.tf = False


FAULTS = tuple(REGISTRY)  # every fault defined above, in the order they apply


class FaultInjector:
    """Applies the configured faults to a stream of frames (see the module docstring)."""

    def __init__(self, cfg: FaultsConfig, active: Sequence[str] | None = None):
        self.cfg = cfg
        self.active = tuple(cfg.active if active is None else active)
        unknown = set(self.active) - set(REGISTRY)
        if unknown:
            raise ValueError(f"unknown faults {sorted(unknown)}; known: {', '.join(REGISTRY)}")
        self.faults = [cls(self) for name, cls in REGISTRY.items() if name in self.active]
        self.onset: float | None = None
        self.rng = np.random.default_rng(cfg.seed)
        self._held: list[Frame] = []
        self._desk: np.ndarray | None = None  # (a, b, c) of the desk's inverse depth

    @property
    def tf_faults(self) -> bool:
        """Whether the camera transform must go out per frame (instead of once, static)."""
        return any(f.tf for f in self.faults)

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
        for f in self.faults:
            out = f.send(frame, self._held)
            if out is not None:
                return out
        return [frame]

    def damage(self, frame: Frame) -> Frame:
        """The frame with the active content and TF faults applied (a copy)."""
        f = dataclasses.replace(frame, rgb=frame.rgb.copy(), depth=frame.depth.astype(np.float32, copy=True))
        hand = self.hand_region(frame.depth) if any(x.hand for x in self.faults) else None
        for x in self.faults:
            x.damage(f, hand)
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


class FlakyPlanner:
    """TEST ONLY: a MotionPlanner whose plans fail (``faults.planner_failure_rate``) or take
    ``faults.planner_delay`` longer, as a planner that times out would. Stops never fail.
    ``table``: its rows of the fault table (rostest arguments, with no camera fault)."""

    table: ClassVar[tuple[str, ...]] = ("planner_failure_rate:=0.5", "planner_delay:=0.3")

    def __init__(self, planner: MotionPlanner, cfg: FaultsConfig, sleep: Callable[[float], None] = time.sleep):
        self.planner, self.cfg, self.sleep = planner, cfg, sleep
        self.robot = planner.robot
        self.rng = np.random.default_rng(cfg.seed)

    @property
    def limits(self) -> Limits:
        """The wrapped planner's limits (retuning sets them there)."""
        return self.planner.limits

    @limits.setter
    def limits(self, limits: Limits) -> None:
        self.planner.limits = limits

    def stop(self, q: np.ndarray, v: np.ndarray) -> Trajectory:
        return self.planner.stop(q, v)

    def to_pose(self, *args: Any, **kwargs: Any) -> Trajectory:
        """MotionPlanner.to_pose, after the injected delay, or the injected failure."""
        self._maybe_fail()
        return self.planner.to_pose(*args, **kwargs)

    def to_joints(self, *args: Any, **kwargs: Any) -> Trajectory:
        """MotionPlanner.to_joints, after the injected delay, or the injected failure."""
        self._maybe_fail()
        return self.planner.to_joints(*args, **kwargs)

    def _maybe_fail(self) -> None:
        if self.cfg.planner_delay > 0:
            self.sleep(self.cfg.planner_delay)
        if self.rng.random() < self.cfg.planner_failure_rate:
            raise PlanningError("injected planner failure (faults.planner_failure_rate)")


def wants_flaky_planner(cfg: FaultsConfig) -> bool:
    """Whether the test-only planner faults are switched on."""
    return cfg.planner_failure_rate > 0 or cfg.planner_delay > 0


def table_cases() -> list[str]:
    """The rows of the fault table (scripts/fault_table.sh), as rostest arguments of
    test/graph/faults.test: each registered fault's, then the planner's."""
    rows = [f"fault:={name} {extra}".strip() for name, cls in REGISTRY.items() for extra in cls.table]
    return rows + [f"fault:=none {extra}" for extra in FlakyPlanner.table]
