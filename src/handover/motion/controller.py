"""The simulated joint_trajectory_controller (the stand-in for ros_control's, SPEC 8).

Semantics of franka_ros's position_joint_trajectory_controller (ros_control's
joint_trajectory_controller), as far as the handover uses them: a new trajectory replaces the
running one from its start time (its stamp) on, or from its arrival if it comes late, and until
then the running one goes on; an empty one stops the arm with a smooth deceleration within the
limits, and the state is held after the end. A trajectory that is not where the arm will be
when it takes over gets refused (the real controller would jump). The fingers move toward the
commanded width at the gripper's speed.
"""

from __future__ import annotations

import numpy as np

from handover.config import MotionConfig
from handover.motion.timing import Limits, Trajectory, hold, stop_trajectory


class SimulatedController:
    """Plays the latest trajectory against time; ``state(now)`` is what /joint_states reports."""

    def __init__(self, cfg: MotionConfig, q0: np.ndarray | None = None):
        self.cfg = cfg
        self.limits = Limits.from_config(cfg)
        # (in force from [s], time origin [s], trajectory), in order; the last one started wins
        self._segments: list[tuple[float, float, Trajectory]] = [
            (-np.inf, 0.0, hold(np.asarray(cfg.home if q0 is None else q0, dtype=float)))
        ]
        self._finger = cfg.gripper.open_width
        self._finger_goal = cfg.gripper.open_width
        self._finger_time = 0.0

    def state(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions and velocities at ``now``."""
        _, origin, traj = self._segments[self._in_force(now)]
        return traj.sample(now - origin)

    def _in_force(self, t: float) -> int:
        return max(i for i, (since, _, _) in enumerate(self._segments) if since <= t or i == 0)

    def command(self, traj: Trajectory | None, start: float, now: float) -> str | None:
        """Splice ``traj`` (starting at ``start``, received at ``now``) in, or stop on None.

        Returns why a trajectory was refused (the arm then stops), or None when accepted.
        """
        self._segments = self._segments[self._in_force(now) :]
        if traj is None:
            self._brake(now)
            return None
        switch = max(start, now)
        expected = traj.sample(switch - start)[0]
        gap = float(np.max(np.abs(expected - self.state(switch)[0])))
        if gap > self.cfg.sim.start_tolerance:
            self._brake(now)
            return f"trajectory refused: it starts {gap:.3f} rad from the arm's state"
        self._segments = [seg for seg in self._segments if seg[0] < switch] + [(switch, start, traj)]
        return None

    def _brake(self, now: float) -> None:
        q, v = self.state(now)
        self._segments = [(now, now, stop_trajectory(q, v, self.limits, self.cfg.timing))]

    def grip(self, width: float, now: float) -> None:
        """Move both fingers toward ``width`` [m] (clamped to the hand's range)."""
        g = self.cfg.gripper
        self._finger = self.finger(now)
        self._finger_goal = float(np.clip(width, min(g.closed_width, g.open_width), max(g.closed_width, g.open_width)))
        self._finger_time = now

    def finger(self, now: float) -> float:
        """Each finger's position [m] (panda_finger_joint1 and 2 move together)."""
        travel = self.cfg.gripper.speed * max(0.0, now - self._finger_time)
        delta = self._finger_goal - self._finger
        return self._finger_goal if abs(delta) <= travel else self._finger + np.sign(delta) * travel
