"""The simulated joint_trajectory_controller, with the command check of a real Panda (SPEC 8).

Semantics of franka_ros's position_joint_trajectory_controller (ros_control's
joint_trajectory_controller), as far as the handover uses them: a new trajectory replaces the
running one from its start time (its stamp) on, or from its arrival if it comes late, and until
then the running one goes on; the state is held after the end. An empty trajectory stops the
arm: in ``franka`` mode as the real controller does (it holds the measured position at once;
franka's ``stop_trajectory_duration`` is 0), in the default ``sim`` mode with a smooth
deceleration within the limits.

A command a real Panda would reject is refused, and the arm stops as on an empty trajectory:
a value that is not finite, a position outside the joint range, a velocity or acceleration
beyond the Panda's own (unscaled) limits, or a jump in position or velocity where it takes
over. The caller logs the reason. The fingers move toward the commanded width at the
gripper's speed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from handover.config import MotionConfig
from handover.motion.timing import Limits, Splice, Trajectory, hold, stop_trajectory
from handover.safety.commands import limit_violations, switch_violations

MODES = ("sim", "franka")


class SimulatedController:
    """Plays the latest trajectory against time; ``state(now)`` is what the joint states report.

    ``lower``/``upper`` are the joint range [rad] (the robot model's); ``mode`` is ``sim`` or
    ``franka`` (how an empty trajectory or a refusal stops the arm, see the module).
    """

    def __init__(
        self,
        cfg: MotionConfig,
        lower: Sequence[float],
        upper: Sequence[float],
        q0: np.ndarray | None = None,
        mode: str = "sim",
    ):
        if mode not in MODES:
            raise ValueError(f"controller mode {mode!r} is not one of {MODES}")
        self.cfg, self.mode = cfg, mode
        self.limits = Limits.from_config(cfg)
        self.robot_limits = Limits(np.asarray(cfg.velocity_limits, float), np.asarray(cfg.acceleration_limits, float))
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self._played = Splice()
        self._played.put(hold(np.asarray(cfg.home if q0 is None else q0, dtype=float)), -np.inf, 0.0)
        self._finger = cfg.gripper.open_width
        self._finger_goal = cfg.gripper.open_width
        self._finger_time = 0.0

    def state(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions and velocities at ``now`` (before the stop in force, after time
        went back, its start)."""
        return self._played.sample(now) or self._played.sample(self._played.first)

    def end_time(self) -> float:
        """When the last trajectory spliced in ends [s] (the arm holds its end after it)."""
        return self._played.end

    def command(self, traj: Trajectory | None, start: float, now: float) -> str | None:
        """Splice ``traj`` (starting at ``start``, received at ``now``) in, or stop on None.

        Returns why a trajectory was refused (the arm then stops), or None when accepted.
        """
        self._played.prune(now)
        if traj is None:
            self._stop(now)
            return None
        switch = max(start, now)
        refused = limit_violations(traj, self.lower, self.upper, self.robot_limits, self.cfg.sim.limit_tolerance)
        if not refused:
            running = self.state(switch)
            refused = switch_violations(
                running, traj.sample(switch - start), self.robot_limits, self.cfg, self.cfg.sim.limit_tolerance
            )
        if refused:
            self._stop(now)
            late = f" ({switch - start:.3f} s after its start)" if switch > start else ""
            return "trajectory refused: " + "; ".join(refused) + late
        self._played.put(traj, switch, start)
        return None

    def follow(self, points: Trajectory, start: float, now: float, stamped: bool) -> str | None:
        """Splice a JointTrajectory's points in as ros_control's controller does, or refuse them.

        ``points.times`` count from ``start`` (the stamp, or the arrival ``now`` when
        ``stamped`` is False) and need not begin at 0. Points already past at the switch are
        dropped, and so is a first point at 0 of an unstamped message; the arm goes from its
        state at the switch to the first remaining point along the interpolation, which the
        limits check then judges with the rest.
        """
        switch = max(start, now)
        at = points.times + start
        first = 1 if not stamped and points.times[0] == 0.0 and len(at) > 1 else 0
        future = np.flatnonzero(at[first:] >= switch) + first
        if len(future) == 0:
            self._stop(now)
            return f"trajectory refused: all its points lie before now ({switch - at[-1]:.3f} s)"
        i = future[0]
        rows = (points.positions[i:], points.velocities[i:], points.accelerations[i:])
        times = at[i:] - switch
        if times[0] > 0.0:
            q, v = self.state(switch)
            rows = tuple(np.vstack((x0, r)) for x0, r in zip((q, v, np.zeros_like(v)), rows, strict=True))
            times = np.concatenate(([0.0], times))
        return self.command(Trajectory(times, *rows), switch, now)

    def _stop(self, now: float) -> None:
        q, v = self.state(now)
        stop = hold(q) if self.mode == "franka" else stop_trajectory(q, v, self.limits, self.cfg.timing)
        self._played.clear()
        self._played.put(stop, now)

    def grip(self, width: float, now: float) -> str | None:
        """Move both fingers toward ``width`` [m] (clamped to the hand's range); returns why a
        width that is not finite was refused (the fingers then stay), or None."""
        if not np.isfinite(width):
            return f"finger width {width} refused: not finite"
        g = self.cfg.gripper
        self._finger = self.finger(now)
        self._finger_goal = float(np.clip(width, min(g.closed_width, g.open_width), max(g.closed_width, g.open_width)))
        self._finger_time = now
        return None

    def finger(self, now: float) -> float:
        """Each finger's position [m] (panda_finger_joint1 and 2 move together)."""
        travel = self.cfg.gripper.speed * max(0.0, now - self._finger_time)
        delta = self._finger_goal - self._finger
        return self._finger_goal if abs(delta) <= travel else self._finger + np.sign(delta) * travel
