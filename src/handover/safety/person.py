"""The person's geometry as the safety side sees it: spheres in one frame, with their velocity.

A :class:`PersonGeometry` is a value: the sphere centres and radii (the sensing uncertainty
already added to the radii), the palm centre and the hand's velocity, in ``frame`` at
``stamp``. :func:`hand_spheres` makes it from the hand keypoints lifted with depth; the
separation monitor reads it in the robot's base frame (:meth:`PersonGeometry.transformed`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handover.config import PersonConfig

# MediaPipe's hand landmarks: the wrist, the knuckles (MCP) of index..pinky, the middle finger's
# knuckle, and each finger's chain from its base to its tip.
WRIST, KNUCKLES, MIDDLE_KNUCKLE = 0, (5, 9, 13, 17), 9
FINGERS = ((0, 1, 2, 3, 4), (5, 6, 7, 8), (9, 10, 11, 12), (13, 14, 15, 16), (17, 18, 19, 20))
PALM = tuple((WRIST, k) for k in KNUCKLES) + tuple(zip(KNUCKLES[:-1], KNUCKLES[1:], strict=True))
PALM_CENTRE = (WRIST, *KNUCKLES)
_BONES = np.array(PALM + tuple((a, b) for f in FINGERS for a, b in zip(f[:-1], f[1:], strict=True)))
_PALM_BONE = np.arange(len(_BONES)) < len(PALM)


@dataclasses.dataclass(frozen=True)
class PersonGeometry:
    """Spheres covering the seen part of the person (hand, forearm where seen).

    ``centers`` (N, 3) [m] and ``radii`` (N,) [m] in ``frame``; ``palm`` (3,) [m] the palm
    centre; ``velocity`` (3,) [m/s] the hand's velocity (zeros when unknown); ``stamp`` [s]."""

    centers: np.ndarray
    radii: np.ndarray
    palm: np.ndarray
    velocity: np.ndarray
    frame: str
    stamp: float

    def __post_init__(self) -> None:
        n = len(self.radii)
        if np.shape(self.centers) != (n, 3) or np.shape(self.palm) != (3,) or np.shape(self.velocity) != (3,):
            raise ValueError(f"a person geometry needs (N, 3) centres for its {n} radii, a 3-vector palm and velocity")

    def transformed(self, T: np.ndarray, frame: str) -> PersonGeometry:
        """The same spheres in ``frame``, ``T`` (4x4) mapping this geometry's frame into it."""
        R, t = T[:3, :3], T[:3, 3]
        return dataclasses.replace(
            self, centers=self.centers @ R.T + t, palm=R @ self.palm + t, velocity=R @ self.velocity, frame=frame
        )


def hand_spheres(
    keypoints: np.ndarray,
    velocity: np.ndarray,
    frame: str,
    stamp: float,
    cfg: PersonConfig,
    forearm: np.ndarray | None = None,
) -> PersonGeometry:
    """Spheres covering the hand whose 21 MediaPipe ``keypoints`` (21, 3) [m] are given in
    ``frame``, moving at ``velocity`` (3,) [m/s]; with ``forearm`` (3,), the unit direction from
    the wrist toward the elbow, also the forearm.

    The palm is covered by chains of spheres along the wrist-knuckle lines and the knuckle line,
    of radius ``palm_ratio`` x the mean knuckle spacing; each finger by a chain along its
    segments (the thumb's from the wrist), radius ``finger_ratio`` x that spacing; the forearm
    by a chain of ``forearm_radius`` over ``forearm_length``. The spheres of a chain are at most
    a radius apart, so each chain covers the capsule of 0.87 x its radius around its segments.
    Every radius is grown by ``sensing_uncertainty`` (Z_d). The palm centre is the mean of the
    wrist and the knuckles. ValueError on non-finite or misshapen input.
    """
    keypoints = np.asarray(keypoints, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    if keypoints.shape != (21, 3) or velocity.shape != (3,):
        raise ValueError(
            f"a hand needs (21, 3) keypoints and a 3-vector velocity, not {keypoints.shape}, {velocity.shape}"
        )
    if not (np.all(np.isfinite(keypoints)) and np.all(np.isfinite(velocity)) and np.isfinite(stamp)):
        raise ValueError("a hand's keypoints, velocity and stamp must be finite")
    spacing = float(np.mean(np.linalg.norm(np.diff(keypoints[list(KNUCKLES)], axis=0), axis=1)))
    palm_r, finger_r = cfg.palm_ratio * spacing, cfg.finger_ratio * spacing
    if not palm_r > 0.0:
        raise ValueError("a hand whose knuckles coincide has no size")
    starts, ends, radii = keypoints[_BONES[:, 0]], keypoints[_BONES[:, 1]], np.where(_PALM_BONE, palm_r, finger_r)
    if forearm is not None:
        forearm = np.asarray(forearm, dtype=float)
        norm = np.linalg.norm(forearm) if forearm.shape == (3,) else np.nan
        if not np.isfinite(norm) or norm < 0.5:
            raise ValueError(f"the forearm direction must be a finite unit 3-vector, got {forearm}")
        wrist = keypoints[WRIST]
        starts = np.vstack([starts, wrist])
        ends = np.vstack([ends, wrist + forearm / norm * cfg.forearm_length])
        radii = np.append(radii, cfg.forearm_radius)
    # n spheres a radius apart at most: fractions 0, 1/(n-1), ..., 1 along each segment
    counts = np.ceil(np.linalg.norm(ends - starts, axis=1) / radii).astype(int) + 1
    seg = np.repeat(np.arange(len(counts)), counts)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(counts) - counts, counts)
    frac = (k / np.maximum(counts[seg] - 1, 1))[:, None]
    return PersonGeometry(
        centers=starts[seg] + frac * (ends[seg] - starts[seg]),
        radii=radii[seg] + cfg.sensing_uncertainty,
        palm=keypoints[list(PALM_CENTRE)].mean(axis=0),
        velocity=velocity,
        frame=frame,
        stamp=float(stamp),
    )
