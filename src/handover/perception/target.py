"""The grasp-from-above target and the reactive update (SPEC 5, thesis Algorithm 2; pose_planner).

Poses are 4x4 matrices in ``panda_link0`` (the node transforms the box with tf2 first). The
target is for ``panda_hand_tcp``: its z is the approach direction (down), its y the direction
the fingers close in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from handover.config import TargetConfig
from handover.fsm import Event, State
from handover.geometry import quaternion_to_matrix
from handover.perception import EventOnce


@dataclass(frozen=True)
class Target:
    """A panda_hand_tcp pose in panda_link0; lateral = fingers close across the long side."""

    pose: np.ndarray
    lateral: bool


def grasp_target(box_pose: np.ndarray, size: np.ndarray, cfg: TargetConfig) -> Target | None:
    """SPEC 5: above the box centre by ``lift``, z along the downward palm normal. Roughly square
    objects get the fixed top-down orientation; long ones have the fingers close across the long
    side (tcp x along the box's x). None when the palm tilts too far for a grasp from above."""
    normal = box_pose[:3, 2]
    if -normal @ np.array([0.0, 0.0, -1.0]) < cfg.min_down_projection:
        return None
    long_side, short_side = float(size[0]), float(size[1])
    square = long_side <= cfg.square_ratio * short_side or (long_side < cfg.small_side and short_side < cfg.small_side)
    top_down = quaternion_to_matrix(cfg.top_down)
    if square:
        rotation = top_down
    else:
        z_axis = -normal
        x_axis = box_pose[:3, 0] - (box_pose[:3, 0] @ z_axis) * z_axis
        x_axis /= np.linalg.norm(x_axis)
        if x_axis @ top_down[:, 0] < 0:  # the nearer of the two symmetric grasps: no wrist flip
            x_axis = -x_axis
        rotation = np.column_stack((x_axis, np.cross(z_axis, x_axis), z_axis))
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = box_pose[:3, 3] + np.array([0.0, 0.0, cfg.lift])
    return Target(pose, lateral=not square)


@dataclass
class PosePlanner:
    """pose_planner's policy for one box (SPEC 4, 5): object_seen / object_lost from the score;
    targets in TRACKING; in MOVING only Algorithm 2 (box centre moved more than reactive_thr
    from the last target -> hand_moved and the new target); nothing in any other state
    (REACHING ignores perception by design, Algorithm 6)."""

    cfg: TargetConfig
    last_centre: np.ndarray | None = None
    once: EventOnce = field(default_factory=EventOnce)

    def state_changed(self) -> None:
        self.once.state_changed()

    def on_box(
        self, state: State | None, box_pose: np.ndarray | None, size: np.ndarray, score: float
    ) -> tuple[list[Event], Target | None]:
        """Events to send and the target to publish (or None) for one box in panda_link0;
        ``box_pose`` None is a frame without an object (its score only)."""
        events: list[Event] = []
        if state is State.NO_OBJECT and score > self.cfg.object_seen_score and self.once(Event.OBJECT_SEEN):
            events.append(Event.OBJECT_SEEN)
        if state is State.TRACKING and score < self.cfg.object_lost_score and self.once(Event.OBJECT_LOST):
            events.append(Event.OBJECT_LOST)
        if box_pose is None or score < self.cfg.object_lost_score or state not in (State.TRACKING, State.MOVING):
            return events, None
        centre = box_pose[:3, 3]
        if state is State.MOVING:
            if self.last_centre is not None and np.linalg.norm(centre - self.last_centre) <= self.cfg.reactive_thr:
                return events, None
            if self.once(Event.HAND_MOVED):
                events.append(Event.HAND_MOVED)
        target = grasp_target(box_pose, size, self.cfg)
        if target is not None:
            self.last_centre = centre.copy()
        return events, target
