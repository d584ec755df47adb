"""The simulated joint_trajectory_controller (the stand-in for ros_control's, SPEC 8).

Semantics of franka_ros's position_joint_trajectory_controller, as far as the handover uses
them: a new trajectory replaces the running one from the current state, an empty one stops
the arm with a smooth deceleration within the limits, and the state is held after the end.
A trajectory that does not start where the arm is gets refused (the real controller would
jump). The fingers move toward the commanded width at the gripper's speed.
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
        self._traj = hold(np.asarray(cfg.home if q0 is None else q0, dtype=float))
        self._start = 0.0
        self._finger = cfg.gripper.open_width
        self._finger_goal = cfg.gripper.open_width
        self._finger_time = 0.0

    def state(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions and velocities at ``now``."""
        return self._traj.sample(now - self._start)

    def command(self, traj: Trajectory | None, start: float, now: float) -> str | None:
        """Replace the running trajectory by ``traj`` (started at ``start``), or stop on None.

        Returns why a trajectory was refused (the arm then stops), or None when accepted.
        """
        q, v = self.state(now)
        if traj is None:
            self._play(stop_trajectory(q, v, self.limits, self.cfg.timing), now)
            return None
        expected = traj.sample(max(0.0, now - start))[0]
        gap = float(np.max(np.abs(expected - q)))
        if start > now + self.cfg.sim.start_tolerance or gap > self.cfg.sim.start_tolerance:
            self._play(stop_trajectory(q, v, self.limits, self.cfg.timing), now)
            return f"trajectory refused: it starts {gap:.3f} rad from the arm's state"
        self._play(traj, start)
        return None

    def _play(self, traj: Trajectory, start: float) -> None:
        self._traj, self._start = traj, start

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
