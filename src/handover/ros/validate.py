"""The checks every message passes where a node converts it: one error type, one reason.

Each function takes a message (or a field of one) and the ``inputs`` slice of the config and
returns the value the core works with, or raises :class:`~handover.ros.convert.InputError`
saying why the message is unusable. The node logs that reason once per throttle period,
naming the topic, and drops the message: nothing downstream sees it. The ranges are
``inputs`` keys (config/handover.yaml, with their units).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import Pose, Vector3
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header

from handover.camera import Intrinsics
from handover.config import InputsConfig
from handover.geometry import pose7_to_matrix
from handover.msg import BoundingBox3DStamped
from handover.msg import PersonGeometry as PersonGeometryMsg
from handover.ros.convert import InputError, image_to_depth_m, image_to_rgb, intrinsics
from handover.safety.person import PersonGeometry

KEYPOINTS = 21  # MediaPipe's hand topology


def frame_id(frame: str) -> str:
    """A frame name tf2 accepts: not empty, not starting with '/'."""
    if not frame:
        raise InputError("empty frame_id")
    if frame.startswith("/"):
        raise InputError(f"frame_id {frame[:40]!r} starts with '/' (tf2 refuses it)")
    return frame


def stamp(header: Header, now: float, cfg: InputsConfig) -> float:
    """The header's stamp [s]; refused when more than ``time_jump`` ahead of ``now`` (a clock
    at 0 has not started: nothing to compare with)."""
    t = header.stamp.to_sec()
    if now > 0 and t > now + cfg.time_jump:
        raise InputError(f"stamped {t - now:.3f} s ahead of the clock")
    return t


def _size(msg: Image | CameraInfo, cfg: InputsConfig) -> None:
    if not (0 < msg.width <= cfg.max_image_side and 0 < msg.height <= cfg.max_image_side):
        raise InputError(f"size {msg.width}x{msg.height} outside 1..{cfg.max_image_side} px")


def layout(msg: Image, cfg: InputsConfig) -> Image:
    """An image whose size is in range and whose data holds its rows (whatever the encoding:
    one byte a pixel at least), without converting it."""
    _size(msg, cfg)
    if msg.step < msg.width or len(msg.data) < msg.step * msg.height:
        raise InputError(f"{msg.width}x{msg.height} image with step {msg.step} and {len(msg.data)} bytes")
    return msg


def rgb(msg: Image, cfg: InputsConfig) -> np.ndarray:
    """A colour image as HxWx3 uint8 RGB (sizes, step, length and encoding checked)."""
    _size(msg, cfg)
    return image_to_rgb(msg)


def depth(msg: Image, cfg: InputsConfig) -> np.ndarray:
    """A depth image as HxW float32 metres (sizes, step, length and encoding checked)."""
    _size(msg, cfg)
    return image_to_depth_m(msg)


def camera_info(msg: CameraInfo, cfg: InputsConfig) -> Intrinsics:
    """The intrinsics: size in range, K finite, fx and fy in ``focal_range``, the principal
    point inside the image."""
    _size(msg, cfg)
    if len(msg.K) != 9 or not np.all(np.isfinite(msg.K)):
        raise InputError(f"K is not 9 finite numbers: {list(msg.K)[:9]}")
    intr = intrinsics(msg)
    lo, hi = cfg.focal_range
    if not (lo <= intr.fx <= hi and lo <= intr.fy <= hi):
        raise InputError(f"focal length fx {intr.fx:.6g}, fy {intr.fy:.6g} px outside {lo:g}..{hi:g}")
    if not (0 <= intr.cx <= intr.width and 0 <= intr.cy <= intr.height):
        raise InputError(f"principal point ({intr.cx:.6g}, {intr.cy:.6g}) outside the {intr.width}x{intr.height} image")
    return intr


def _vector(v: Sequence[float], what: str, cfg: InputsConfig) -> np.ndarray:
    a = np.array(v, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} {a} is not finite")
    if np.max(np.abs(a)) > cfg.max_distance:
        raise InputError(f"{what} {a} beyond {cfg.max_distance:g} m")
    return a


def pose(msg: Pose, cfg: InputsConfig) -> np.ndarray:
    """A Pose as a 4x4 matrix: position finite and within ``max_distance``, the quaternion
    finite and of norm 1 within ``unit_tolerance``."""
    p, q = msg.position, msg.orientation
    position = _vector((p.x, p.y, p.z), "position", cfg)
    quaternion = np.array((q.x, q.y, q.z, q.w), dtype=float)
    norm = np.linalg.norm(quaternion) if np.all(np.isfinite(quaternion)) else np.nan
    if not abs(norm - 1.0) <= cfg.unit_tolerance:
        raise InputError(f"quaternion {quaternion} is not a unit quaternion (norm {norm:.6g})")
    return pose7_to_matrix((*position, *quaternion))


def points(p: np.ndarray, cfg: InputsConfig) -> np.ndarray:
    """An (N, 3) array of points [m]: finite, each within ``max_distance``."""
    p = np.asarray(p, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise InputError("points not finite")
    if len(p) and np.max(np.abs(p)) > cfg.max_distance:
        raise InputError(f"a point {np.max(np.abs(p)):.6g} m away, beyond {cfg.max_distance:g} m")
    return p


def direction(msg: Vector3, cfg: InputsConfig) -> np.ndarray:
    """A unit vector (the palm normal): finite, norm 1 within ``unit_tolerance``."""
    v = np.array((msg.x, msg.y, msg.z), dtype=float)
    # a huge component would square to inf: anything beyond 2 is no unit vector anyway
    norm = np.linalg.norm(v) if np.all(np.isfinite(v)) and np.max(np.abs(v)) <= 2.0 else np.nan
    if not abs(norm - 1.0) <= cfg.unit_tolerance:
        raise InputError(f"{v} is not a direction of length 1")
    return v / norm


def size(msg: Vector3, cfg: InputsConfig) -> np.ndarray:
    """A box size [m]: finite, each side in 0..``max_distance``."""
    s = _vector((msg.x, msg.y, msg.z), "size", cfg)
    if np.any(s < 0):
        raise InputError(f"size {s} has a negative side")
    return s


def probability(value: float) -> float:
    """A score in 0..1."""
    if not 0.0 <= value <= 1.0:
        raise InputError(f"probability {value!r} outside 0..1")
    return float(value)


def box(msg: BoundingBox3DStamped, cfg: InputsConfig) -> tuple[str, np.ndarray, np.ndarray, float]:
    """A box's frame, pose (4x4), size [m] and score, each checked as above."""
    return frame_id(msg.header.frame_id), pose(msg.center, cfg), size(msg.size, cfg), probability(msg.probability)


def person(msg: PersonGeometryMsg, cfg: InputsConfig) -> PersonGeometry:
    """The person's geometry: a frame, 1..``max_spheres`` spheres, as many radii as centres,
    centres and palm finite and within ``max_distance``, radii positive and within it, the
    velocity finite."""
    frame = frame_id(msg.header.frame_id)
    if not msg.centers or len(msg.centers) != len(msg.radii):
        raise InputError(f"{len(msg.centers)} sphere centres and {len(msg.radii)} radii")
    if len(msg.centers) > cfg.max_spheres:
        raise InputError(f"{len(msg.centers)} spheres, more than {cfg.max_spheres}")
    centers = points(np.array([(c.x, c.y, c.z) for c in msg.centers], dtype=float), cfg)
    radii = np.array(msg.radii, dtype=float)
    bad = radii[~((radii > 0) & (radii <= cfg.max_distance))]
    if len(bad):
        raise InputError(f"a sphere radius {float(bad[0])!r} m outside 0..{cfg.max_distance:g}")
    palm = _vector((msg.palm.x, msg.palm.y, msg.palm.z), "palm", cfg)
    velocity = np.array((msg.velocity.x, msg.velocity.y, msg.velocity.z), dtype=float)
    if not np.all(np.isfinite(velocity)):
        raise InputError(f"velocity {velocity} is not finite")
    return PersonGeometry(centers, radii, palm, velocity, frame, msg.header.stamp.to_sec())


def keypoints(x: Sequence[int], y: Sequence[int]) -> np.ndarray:
    """The 21 hand keypoints [px] as a (21, 2) float array."""
    if len(x) != len(y):
        raise InputError(f"x and y differ in length ({len(x)} x, {len(y)} y)")
    if len(x) != KEYPOINTS:
        raise InputError(f"has {len(x)} keypoints (a hand has {KEYPOINTS})")
    return np.column_stack((np.asarray(x, dtype=float), np.asarray(y, dtype=float)))


def joint_state(
    msg: JointState, joints: Sequence[str], velocity_limits: Sequence[float], cfg: InputsConfig
) -> tuple[np.ndarray, np.ndarray] | None:
    """Positions and velocities [rad, rad/s] of ``joints`` in that order; None when the
    message carries none of them (another device's joints, e.g. the gripper alone).

    Refused: names repeated or only some of ``joints``, fewer positions (or, when present,
    velocities) than names, non-finite values, a position beyond ``joint_position_bound`` or a
    velocity beyond (1 + ``joint_velocity_margin``) x ``velocity_limits``.
    """
    names = list(msg.name)
    if len(set(names)) != len(names):
        raise InputError("joint names repeated")
    present = [n for n in joints if n in names]
    if not present:
        return None
    if len(present) != len(joints):
        raise InputError(f"joints {sorted(set(joints) - set(present))} missing")
    if len(msg.position) != len(names) or (len(msg.velocity) and len(msg.velocity) != len(names)):
        raise InputError(f"{len(names)} names, {len(msg.position)} positions, {len(msg.velocity)} velocities")
    order = [names.index(n) for n in joints]
    q = np.array([msg.position[i] for i in order], dtype=float)
    v = np.array([msg.velocity[i] for i in order] if len(msg.velocity) else np.zeros(len(order)), dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise InputError("joint positions or velocities not finite")
    if np.max(np.abs(q)) > cfg.joint_position_bound:
        raise InputError(f"joint position {np.max(np.abs(q)):.6g} rad beyond {cfg.joint_position_bound:g}")
    bound = (1.0 + cfg.joint_velocity_margin) * np.asarray(velocity_limits, dtype=float)
    if np.any(np.abs(v) > bound):
        worst = int(np.argmax(np.abs(v) / bound))
        raise InputError(f"joint {joints[worst]} velocity {v[worst]:.6g} rad/s beyond {bound[worst]:.4g}")
    return q, v
