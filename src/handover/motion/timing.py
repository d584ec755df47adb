"""Time parameterisation (TOPP-RA), the smooth stop, sampled joint trajectories and their splicing.

TOPP-RA's ``ParametrizeConstAccel`` is used because its output stays inside the velocity and
acceleration limits; the default spline parametrizer overshot the acceleration by up to 1.27x
(PLATFORM.md). Limits are the Panda's (SPEC 8) times the selected profile's scaling.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
import toppra.parametrizer

from handover.config import MotionConfig, TimingConfig


class PlanningError(RuntimeError):
    """No collision-free joint path, or no timing of it within the limits (the message says why):
    the strategies turn it into a log line, motion_failed and no motion."""


toppra.setup_logging("WARNING")


@dataclass(frozen=True)
class Limits:
    """Per-joint velocity [rad/s] and acceleration [rad/s^2] bounds, already scaled."""

    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def from_config(cls, cfg: MotionConfig, profile: str | None = None) -> Limits:
        """The limits of ``profile`` (default: the configured one) from ``motion.profiles``."""
        scaling = getattr(cfg.profiles, profile or cfg.profile)
        return cls(
            np.asarray(cfg.velocity_limits, dtype=float) * scaling.velocity_scaling,
            np.asarray(cfg.acceleration_limits, dtype=float) * scaling.acceleration_scaling,
        )


@dataclass(frozen=True)
class ToolSpeed:
    """A cap on the tool's Cartesian speed: ``limit`` [m/s], ``jacobian(q)`` the tool's (3, 7)
    linear velocity Jacobian in the base frame."""

    limit: float
    jacobian: Callable[[np.ndarray], np.ndarray]

    def speeds(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """The tool's speed [m/s] at each (q, dq) sample."""
        return np.array([np.linalg.norm(self.jacobian(q) @ dq) for q, dq in zip(positions, velocities, strict=True)])


@dataclass(frozen=True)
class Trajectory:
    """Joint samples against time from the trajectory's start (what one JointTrajectory carries)."""

    times: np.ndarray  # (N,) [s], times[0] == 0
    positions: np.ndarray  # (N, 7) [rad]
    velocities: np.ndarray  # (N, 7) [rad/s]
    accelerations: np.ndarray  # (N, 7) [rad/s^2]

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity at ``t`` (cubic Hermite between samples, held after the end)."""
        if t >= self.times[-1]:
            return self.positions[-1].copy(), np.zeros_like(self.positions[-1])
        if t <= 0.0:
            return self.positions[0].copy(), self.velocities[0].copy()
        i = bisect.bisect_right(self.times, t) - 1
        h = self.times[i + 1] - self.times[i]
        s = (t - self.times[i]) / h
        p0, p1 = self.positions[i], self.positions[i + 1]
        m0, m1 = self.velocities[i] * h, self.velocities[i + 1] * h
        s2, s3 = s * s, s * s * s
        q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1
        dq = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / h
        return q, dq

    def then(self, other: Trajectory) -> Trajectory:
        """This trajectory followed by ``other`` (which must start where this one ends)."""
        return Trajectory(
            np.concatenate((self.times, other.times[1:] + self.duration)),
            np.concatenate((self.positions, other.positions[1:])),
            np.concatenate((self.velocities, other.velocities[1:])),
            np.concatenate((self.accelerations, other.accelerations[1:])),
        )


class Splice:
    """Trajectories in force one after another, as ros_control's joint_trajectory_controller
    splices them: one put in from ``since`` replaces those in force from ``since`` on and plays,
    against time from its ``origin``, until the next one's ``since``; the last holds its end.

    Both the simulated controller and the motion node's commander keep their books so, which
    keeps what the node believes the controller plays faithful to what it plays.
    """

    def __init__(self) -> None:
        self._segments: list[tuple[float, float, Trajectory]] = []  # (since, origin, trajectory) by since

    def __bool__(self) -> bool:
        return bool(self._segments)

    @property
    def first(self) -> float:
        """When the earliest trajectory kept comes in force [s] (inf when none is)."""
        return self._segments[0][0] if self._segments else math.inf

    @property
    def end(self) -> float:
        """When the last trajectory ends [s] (-inf when none is kept)."""
        if not self._segments:
            return -math.inf
        _, origin, traj = self._segments[-1]
        return origin + traj.duration

    def put(self, traj: Trajectory, since: float, origin: float | None = None) -> None:
        """``traj`` in force from ``since``, timed from ``origin`` (default ``since``)."""
        origin = since if origin is None else origin
        self._segments = [seg for seg in self._segments if seg[0] < since] + [(since, origin, traj)]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Positions and velocities at ``t`` from the trajectory in force then; None before the first."""
        for since, origin, traj in reversed(self._segments):
            if since <= t:
                return traj.sample(t - origin)
        return None

    def prune(self, t: float) -> None:
        """Drop the trajectories over by ``t`` (a later one in force from ``t`` or before)."""
        while len(self._segments) > 1 and self._segments[1][0] <= t:
            del self._segments[0]

    def clear(self) -> None:
        self._segments = []


def time_parameterize(path: np.ndarray, limits: Limits, cfg: TimingConfig, tool: ToolSpeed | None = None) -> Trajectory:
    """Time-optimal rest-to-rest timing of a (N, 7) waypoint path within ``limits`` (TOPP-RA)
    and, with ``tool``, with the tool no faster than ``tool.limit`` anywhere along it.

    The path parameter is the cumulative joint distance, so the spline through densified
    waypoints stays near the checked polyline; a two-point path stays an exact line. The tool
    limit is a joint velocity limit varying along the path: at s, joint i may move at
    |q_i'(s)| v_max / ||J(q(s)) q'(s)||, which caps the path speed at v_max / ||J q'|| (exact
    at the grid points; the rescaling below covers the samples between them).
    """
    path = np.asarray(path, dtype=float)
    length = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))))
    if length[-1] < 1e-9:
        return hold(path[0])
    spline = toppra.SplineInterpolator(length, path)
    alim = np.column_stack((-limits.acceleration, limits.acceleration))
    grid = np.linspace(0.0, length[-1], cfg.gridpoints)
    if tool is None:
        velocity = toppra.constraint.JointVelocityConstraint(np.column_stack((-limits.velocity, limits.velocity)))
    else:
        velocity = toppra.constraint.JointVelocityConstraintVarying(lambda s: _tool_vlim(spline, s, limits, tool))
    instance = toppra.algorithm.TOPPRA(
        [velocity, toppra.constraint.JointAccelerationConstraint(alim)], spline, gridpoints=grid
    )
    sd = instance.compute_parameterization(0.0, 0.0)[1]
    if sd is None:
        raise PlanningError("TOPP-RA found no time parameterisation")
    timed = toppra.parametrizer.ParametrizeConstAccel(spline, grid, sd)
    # The path acceleration is constant between grid points and jumps at them: samples at those
    # instants (and evenly between) let the controller's cubic interpolation follow the motion;
    # evenly spaced samples alone let it overshoot the acceleration by up to 1.4x between them.
    knots = np.concatenate(([0.0], np.cumsum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:]))))
    # TOPP-RA keeps the limits at its grid points only: between them the curvature of a detour's
    # spline pushes a joint's acceleration past its limit (up to 1.08x measured). Slowing the
    # whole motion down uniformly by k (velocities / k, accelerations / k^2) brings every
    # sample sent back inside; a straight segment has no curvature and needs k = 1.
    scale = 1.0
    for _ in range(cfg.rescale_rounds):
        traj = _sampled(timed, path, knots * scale, scale, cfg.sample_period)
        excess = _excess(traj, limits, tool)
        if excess <= 1.0:
            break
        scale *= excess * (1.0 + cfg.rescale_margin)
    else:
        raise PlanningError(f"the timed path stays {excess:.3f}x beyond the limits after rescaling")
    return traj


def _sampled(timed, path: np.ndarray, knots: np.ndarray, scale: float, period: float) -> Trajectory:
    """TOPP-RA's trajectory slowed down by ``scale``, sampled at every knot [s] (the grid points'
    times) and evenly between them, every ``period`` at most."""
    spans = zip(knots[:-1], knots[1:], strict=True)
    pieces = [np.linspace(a, b, max(1, math.ceil((b - a) / period)) + 1)[1:] for a, b in spans]
    ts = np.concatenate([[0.0], *pieces])
    s = np.minimum(ts / scale, timed.duration)
    positions = timed(s)
    positions[0], positions[-1] = path[0], path[-1]
    velocities = timed(s, 1) / scale
    velocities[0] = velocities[-1] = 0.0
    return Trajectory(ts, positions, velocities, timed(s, 2) / scale**2)


def _tool_vlim(spline, s: float, limits: Limits, tool: ToolSpeed) -> np.ndarray:
    """The (7, 2) joint velocity bounds at path parameter ``s`` that keep both the joint limits
    and the tool under ``tool.limit``; a joint that does not move along the path keeps its own."""
    q, dq = spline(s), spline(s, 1)
    tcp = float(np.linalg.norm(tool.jacobian(q) @ dq))
    vmax = limits.velocity.copy()
    if tcp > 1e-9:
        moving = np.abs(dq) > 1e-9
        vmax[moving] = np.minimum(vmax[moving], np.abs(dq[moving]) * tool.limit / tcp)
    return np.column_stack((-vmax, vmax))


def _excess(traj: Trajectory, limits: Limits, tool: ToolSpeed | None = None) -> float:
    """The time scaling still needed for ``traj`` to keep ``limits`` (and ``tool``): 1 when it does.

    Accelerations count both as sampled and as the velocity change between samples (what the
    controller, and the command checker, see); both shrink with the square of the scaling.
    """
    dv = np.diff(traj.velocities, axis=0) / np.diff(traj.times)[:, None]
    speed = float(np.max(np.abs(traj.velocities) / limits.velocity))
    if tool is not None:
        speed = max(speed, float(np.max(tool.speeds(traj.positions, traj.velocities))) / tool.limit)
    accel = max(np.max(np.abs(dv) / limits.acceleration), np.max(np.abs(traj.accelerations) / limits.acceleration))
    return max(1.0, speed, math.sqrt(float(accel)))


def hold(q: np.ndarray) -> Trajectory:
    """A trajectory that stays at ``q`` (one sample)."""
    q = np.asarray(q, dtype=float)
    zero = np.zeros((1, len(q)))
    return Trajectory(np.zeros(1), q[None, :].copy(), zero, zero.copy())


def stop_trajectory(q: np.ndarray, v: np.ndarray, limits: Limits, cfg: TimingConfig) -> Trajectory:
    """Decelerate from (q, v) to rest along v, every joint at a constant rate within its limit.

    All joints share the stop time T = max_i |v_i| / a_i, so the motion stays on the line the
    arm was heading along and no joint exceeds its acceleration limit. A velocity beyond
    ``limits.velocity`` (no arm commanded within them moves so; a corrupt joint state does) is
    scaled down along its direction to the limits first, which bounds T and the sample count.
    PlanningError for a non-finite state: there is no direction to stop along.
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise PlanningError(f"no stop from a non-finite joint state (q {q}, v {v})")
    if np.max(np.abs(v)) < cfg.stop_min_speed:
        return hold(q)
    v = v / max(1.0, float(np.max(np.abs(v) / limits.velocity)))
    stop_time = float(np.max(np.abs(v) / limits.acceleration))
    n = max(2, math.ceil(stop_time / cfg.sample_period) + 1)
    ts = np.linspace(0.0, stop_time, n)[:, None]
    decel = -v / stop_time
    positions = q + v * ts + 0.5 * decel * ts * ts
    velocities = v + decel * ts
    velocities[-1] = 0.0
    return Trajectory(ts[:, 0], positions, velocities, np.repeat(decel[None, :], n, axis=0))


class JointHistory:
    """Recent joint states by time, to know where the arm was at a camera frame's stamp.

    A stamp more than ``time_jump`` ahead of the clock is refused (one such state would evict
    every real one); one more than ``horizon`` behind the newest restarts the history (time went
    back: a bag restarted). :meth:`add` says which happened, for the node to log.
    """

    def __init__(self, horizon: float, time_jump: float):
        self.horizon, self.time_jump = horizon, time_jump
        self._times: deque[float] = deque()
        self._positions: deque[np.ndarray] = deque()

    def add(self, t: float, q: np.ndarray, now: float) -> str | None:
        """Store the joints ``q`` stamped ``t`` (clock ``now``) [s]; None, or why the state was
        refused or the history restarted."""
        if t > now + self.time_jump:
            return f"joint state stamped {t - now:.3f} s ahead of the clock refused"
        reset = None
        if self._times and t <= self._times[-1]:
            if t >= self._times[-1] - self.horizon:
                return None  # out of order within the horizon: the interpolation keeps the newer ones
            reset = f"time went back {self._times[-1] - t:.3f} s: joint history restarted"
            self._times.clear()
            self._positions.clear()
        self._times.append(t)
        self._positions.append(np.asarray(q, dtype=float))
        while self._times and self._times[0] < t - self.horizon:
            self._times.popleft()
            self._positions.popleft()
        return reset

    def at(self, t: float, tolerance: float) -> np.ndarray | None:
        """Joints at ``t``, interpolated linearly; None when ``t`` is further than ``tolerance``
        outside the stored span (never a guess from stale data)."""
        if not self._times or t < self._times[0] - tolerance or t > self._times[-1] + tolerance:
            return None
        times = list(self._times)
        i = bisect.bisect_right(times, t)
        if i == 0:
            return self._positions[0].copy()
        if i == len(times):
            return self._positions[-1].copy()
        s = (t - times[i - 1]) / (times[i] - times[i - 1])
        return (1 - s) * self._positions[i - 1] + s * self._positions[i]
