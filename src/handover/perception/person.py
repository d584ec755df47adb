"""The person's geometry from one frame: the hand's keypoints lifted to 3D, the forearm's
direction where the depth shows it, the palm's velocity.

The mediapipe node has the keypoints, the aligned depth and the intrinsics of each frame; it
publishes what :class:`PersonSensor` makes of them (``person_geometry``) for the separation
monitor and rviz. Every detected hand counts here, offered or not: a fist coming at the arm is
a person as much as an offered palm. The keypoints read the hand's front surface; the spheres'
radii (handover.safety.person.hand_spheres) cover its thickness.
"""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
from scipy import ndimage

from handover.camera import Intrinsics
from handover.config import ExtractorConfig, PersonConfig
from handover.perception import PerceptionError
from handover.perception.hands import Hand, hand_depth
from handover.safety.person import MIDDLE_KNUCKLE, WRIST, PersonGeometry, hand_spheres


def lift_keypoints(depth: np.ndarray, intr: Intrinsics, keypoints: np.ndarray, cfg: ExtractorConfig) -> np.ndarray:
    """The (21, 3) keypoints in the camera frame [m]: each at the depth under it when that lies
    within the hand's depth range (``hand_depth``), else (a hole, the wall behind a finger, a
    keypoint outside the image) at the hand's median depth. PerceptionError as ``hand_depth``:
    too few valid depths, or keypoints that read two surfaces."""
    median, near, far = hand_depth(depth, keypoints, cfg)
    kps = np.asarray(keypoints, dtype=float)
    h, w = depth.shape
    uv = np.zeros((len(kps), 2), dtype=int)
    inside = np.all(np.isfinite(kps), axis=1)
    uv[inside] = np.floor(kps[inside]).astype(int)
    inside &= (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    z = np.full(len(kps), median)
    read = np.asarray(depth, dtype=float)[uv[inside, 1], uv[inside, 0]]
    own = np.isfinite(read) & (read >= near) & (read <= far)
    z[np.flatnonzero(inside)[own]] = read[own]
    return intr.deproject(kps[:, 0], kps[:, 1], z)


def forearm_direction(
    depth: np.ndarray, intr: Intrinsics, keypoints: np.ndarray, points: np.ndarray, cfg: PersonConfig
) -> np.ndarray | None:
    """The forearm's unit direction in the camera frame, from the wrist toward the elbow, or None
    when the camera does not see it. ``keypoints`` (21, 2) [px] and their lift ``points``
    (21, 3) [m] (``lift_keypoints``), ``depth`` aligned to them [m] (NaN or 0: no depth).

    The forearm leaves the wrist away from the middle knuckle. A grid of ``forearm_rows`` x
    ``forearm_columns`` pixels samples the image strip beyond the wrist along that direction,
    ``forearm_halfwidth`` either side of it and ``forearm_length`` long at the wrist's depth.
    The forearm is the samples connected to the wrist (the first row's within
    ``forearm_radius`` of it, at its depth) through neighbours whose depths differ by
    ``forearm_depth_step`` at most: it is one continuous surface, and whatever lies behind it
    (a wall, the desk under a raised hand) is a step away, however near the wrist's depth it
    comes elsewhere in the strip. Its samples, deprojected, must be at least
    ``forearm_min_points``, reach ``forearm_min_extent`` from the wrist along their principal
    axis and be elongated (first to second singular value at least ``forearm_min_elongation``:
    a surface filling the strip is not a limb); the axis, pointing away from the wrist, must lie
    within ``forearm_max_bend`` of the knuckle-to-wrist direction. A second strip along the axis
    found refines it when it passes the same tests and turns it by ``forearm_max_turn`` at most.
    """
    wrist_px, knuckle_px = np.asarray(keypoints, dtype=float)[[WRIST, MIDDLE_KNUCKLE]]
    wrist, knuckle = np.asarray(points, dtype=float)[[WRIST, MIDDLE_KNUCKLE]]
    if not (np.all(np.isfinite(wrist_px - knuckle_px)) and np.all(np.isfinite(wrist)) and wrist[2] > 0):
        return None
    axis = _forearm_axis(depth, intr, wrist_px, wrist_px - knuckle_px, wrist, wrist - knuckle, cfg)
    if axis is None:
        return None
    # again along the axis found: a bent wrist's forearm leaves the first strip at its side, which
    # biases the axis toward the strip's; a second look that turns far took in something else
    ahead = intr.project(wrist + axis * cfg.forearm_length) - wrist_px
    again = _forearm_axis(depth, intr, wrist_px, ahead, wrist, wrist - knuckle, cfg)
    return again if again is not None and again @ axis >= np.cos(np.radians(cfg.forearm_max_turn)) else axis


def _forearm_axis(
    depth: np.ndarray,
    intr: Intrinsics,
    wrist_px: np.ndarray,
    ahead: np.ndarray,
    wrist: np.ndarray,
    outward: np.ndarray,
    cfg: PersonConfig,
) -> np.ndarray | None:
    """``forearm_direction`` with the strip along the image direction ``ahead`` [px]."""
    norm = np.linalg.norm(ahead)
    if not norm > 0:
        return None
    ahead = ahead / norm
    scale = intr.fx / wrist[2]  # [px/m] at the wrist's depth
    s = np.linspace(0.0, cfg.forearm_length * scale, cfg.forearm_rows)
    t = np.linspace(-cfg.forearm_halfwidth * scale, cfg.forearm_halfwidth * scale, cfg.forearm_columns)
    uv = wrist_px + s[:, None, None] * ahead + t[None, :, None] * np.array([-ahead[1], ahead[0]])
    px = np.floor(uv).astype(int)
    h, w = depth.shape
    inside = (px[..., 0] >= 0) & (px[..., 0] < w) & (px[..., 1] >= 0) & (px[..., 1] < h)
    z = np.full(inside.shape, np.nan)
    z[inside] = depth[px[inside, 1], px[inside, 0]]  # only the samples converted to float
    z[~(z > 0)] = np.nan  # no depth: NaN, 0 (or negative)
    # the grid's graph as an image twice as fine, labelled 4-connected: the samples at even (row,
    # column), between two neighbours a link set when their depths differ by a step at most
    step = cfg.forearm_depth_step
    graph = np.zeros((2 * z.shape[0] - 1, 2 * z.shape[1] - 1), dtype=bool)
    graph[::2, ::2] = np.isfinite(z)
    graph[::2, 1::2] = np.abs(z[:, 1:] - z[:, :-1]) <= step  # NaN is never near
    graph[1::2, ::2] = np.abs(z[1:] - z[:-1]) <= step
    label = ndimage.label(graph)[0][::2, ::2]
    # seeded at the wrist: first-row samples within a forearm's radius of it, at its depth
    seeds = (np.abs(t) <= cfg.forearm_radius * scale) & (np.abs(z[0] - wrist[2]) <= step)
    wrists = np.zeros(label.max() + 1, dtype=bool)
    wrists[label[0][seeds]] = True
    keep = wrists[label] & (label > 0)
    if np.count_nonzero(keep) < max(cfg.forearm_min_points, 3):  # a line needs a few points
        return None
    cloud = intr.deproject(uv[keep][:, 0], uv[keep][:, 1], z[keep])
    _, sv, vt = np.linalg.svd(cloud - cloud.mean(axis=0), full_matrices=False)
    axis = vt[0] if vt[0] @ (cloud.mean(axis=0) - wrist) >= 0 else -vt[0]
    reach = float(np.max((cloud - wrist) @ axis))
    bend = np.degrees(np.arccos(np.clip(axis @ outward / max(np.linalg.norm(outward), 1e-9), -1.0, 1.0)))
    if reach < cfg.forearm_min_extent or sv[0] < cfg.forearm_min_elongation * sv[1] or bend > cfg.forearm_max_bend:
        return None
    return axis


class PalmVelocity:
    """The palm's velocity [m/s]: the least-squares slope of its centres over the last ``window``
    seconds, stretched back to the centre before when the window holds only the newest (the
    chain dropped frames under load: a lunge seen in two frames far apart still has its speed).
    Zeros (unknown) until two centres are at most ``max_gap`` apart; a longer gap, or time going
    back (a bag restarted), starts afresh."""

    def __init__(self, window: float, max_gap: float) -> None:
        self.window, self.max_gap = window, max_gap
        self._samples: deque[tuple[float, np.ndarray]] = deque()

    def update(self, palm: np.ndarray, stamp: float) -> np.ndarray:
        if self._samples and not 0.0 < stamp - self._samples[-1][0] <= self.max_gap:
            self._samples.clear()
        self._samples.append((stamp, np.asarray(palm, dtype=float)))
        while self._samples[0][0] < stamp - self.window and len(self._samples) > 2:
            self._samples.popleft()
        if len(self._samples) < 2:
            return np.zeros(3)
        t = np.array([s for s, _ in self._samples])
        p = np.array([c for _, c in self._samples])
        dt = t - t.mean()
        return (dt @ (p - p.mean(axis=0))) / float(dt @ dt)


class PersonSensor:
    """One frame's hand (keypoints, aligned depth, intrinsics) -> the person's geometry in the
    camera frame (the forearm's spheres too where the depth shows it, ``forearm_direction``), or
    None when the frame has no hand or no usable depth for it."""

    def __init__(self, extractor: ExtractorConfig, person: PersonConfig) -> None:
        self.extractor, self.person = extractor, person
        self.velocity = PalmVelocity(person.velocity_window, person.velocity_max_gap)

    def update(
        self, hand: Hand | None, depth: np.ndarray | None, intr: Intrinsics | None, frame: str, stamp: float
    ) -> PersonGeometry | None:
        if hand is None or depth is None or intr is None:
            return None
        try:
            points = lift_keypoints(depth, intr, hand.keypoints, self.extractor)
            forearm = forearm_direction(depth, intr, hand.keypoints, points, self.person)
            geometry = hand_spheres(points, np.zeros(3), frame, stamp, self.person, forearm)
        except (PerceptionError, ValueError):
            return None  # the tracker says why for an offered palm; any other hand (or a degenerate one) quietly
        return dataclasses.replace(geometry, velocity=self.velocity.update(geometry.palm, stamp))
