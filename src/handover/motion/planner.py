"""Joint-space planning with OMPL: the straight segment first, RRTConnect when it collides.

With only the desk and the hand's keep-out in the world the straight joint segment is valid
almost always and costs a millisecond to check, so RRTConnect (plus OMPL's simplifier) runs
only for the rare detour. Every check uses the robot's inflated geometry; the path is then
densified so that the spline TOP-RA fits through it stays close to what was checked.

Plans are reproducible where OMPL lets them be: its random seed can be set once per process
(``planner.seed``, before the first random number), and the simplifier runs to convergence
instead of against a wall-clock budget, so the same process asked the same questions gets the
same paths whatever the machine's load.
"""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from handover.config import MotionConfig, PlannerConfig
from handover.motion.robot import PandaRobot
from handover.motion.timing import (
    Limits,
    PlanningError,
    ToolSpeed,
    Trajectory,
    stop_trajectory,
    time_parameterize,
)

_seeded: list[int] = []


class JointPlanner:
    """Plans collision-free joint paths for one :class:`PandaRobot` (its current world)."""

    def __init__(self, robot: PandaRobot, cfg: PlannerConfig):
        self.robot, self.cfg = robot, cfg
        ou.setLogLevel(ou.LOG_WARN)
        if not _seeded:  # OMPL's seed can be set only before its first random number
            ou.RNG.setSeed(cfg.seed)
            _seeded.append(cfg.seed)
        n = len(robot.lower)
        self.space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(robot.lower[i]))
            bounds.setHigh(i, float(robot.upper[i]))
        self.space.setBounds(bounds)
        self.setup = og.SimpleSetup(self.space)
        self.setup.setStateValidityChecker(lambda state: robot.is_valid(self._array(state)))
        si = self.setup.getSpaceInformation()
        self.space.setup()
        si.setStateValidityCheckingResolution(cfg.resolution / si.getMaximumExtent())
        planner = og.RRTConnect(si)
        planner.setRange(cfg.range)
        self.setup.setPlanner(planner)
        self._start, self._goal = self.space.allocState(), self.space.allocState()

    def _array(self, state) -> np.ndarray:
        return np.fromiter((state[i] for i in range(len(self.robot.lower))), dtype=float)

    def segment_valid(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """The straight joint segment, checked every ``resolution`` rad (end points included)."""
        steps = max(1, math.ceil(float(np.max(np.abs(q1 - q0))) / self.cfg.resolution))
        return all(self.robot.is_valid(q0 + (q1 - q0) * (i / steps)) for i in range(steps + 1))

    def plan(self, q_start: np.ndarray, q_goal: np.ndarray) -> np.ndarray:
        """A (N, 7) waypoint path from start to goal (a detour is densified to ``max_segment``)."""
        for name, q in (("start", q_start), ("goal", q_goal)):
            if not self.robot.is_valid(q):
                raise PlanningError(f"the {name} state is outside the joint limits or in collision")
        if self.segment_valid(q_start, q_goal):
            return np.array([q_start, q_goal])
        for i, (a, b) in enumerate(zip(q_start, q_goal, strict=True)):
            self._start[i], self._goal[i] = float(a), float(b)
        self.setup.clear()
        self.setup.setStartAndGoalStates(self._start, self._goal)
        self.setup.setup()
        solved = self.setup.solve(self.cfg.timeout)
        if not solved or not self.setup.haveExactSolutionPath():
            raise PlanningError(f"RRTConnect found no path in {self.cfg.timeout:.2f} s")
        path = self.setup.getSolutionPath()
        self.setup.getPathSimplifier().simplifyMax(path)
        waypoints = np.array([self._array(path.getState(i)) for i in range(path.getStateCount())])
        return densify(waypoints, self.cfg.max_segment)


def densify(waypoints: np.ndarray, max_segment: float) -> np.ndarray:
    """Insert points so that no joint moves more than ``max_segment`` between two waypoints."""
    out = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
        n = max(1, math.ceil(float(np.max(np.abs(b - a))) / max_segment))
        out.extend(a + (b - a) * (i / n) for i in range(1, n + 1))
    return np.array(out)


class MotionPlanner:
    """The full replan the strategies call: stop from the current state, IK, path, TOPP-RA.

    A replan starts where the arm is, moving: the stop segment brings the current velocity to
    rest within the limits and the new path starts where that stop ends, so the trajectory
    sent is continuous in position and velocity (Algorithm 3, "stop current motion", then plan).
    """

    def __init__(self, cfg: MotionConfig, robot: PandaRobot | None = None, profile: str | None = None):
        self.cfg = cfg
        self.robot = robot or PandaRobot(cfg)
        self.paths = JointPlanner(self.robot, cfg.planner)
        self.limits = Limits.from_config(cfg, profile)

    def stop(self, q: np.ndarray, v: np.ndarray) -> Trajectory:
        return stop_trajectory(q, v, self.limits, self.cfg.timing)

    def tool(self, limit: float | None) -> ToolSpeed | None:
        """The TCP speed cap of ``limit`` [m/s] (None: the profile's joint limits alone)."""
        if limit is None:
            return None
        if not limit > 0.0:
            raise PlanningError(f"no motion within a tool speed limit of {limit} m/s (a stop, not a plan)")
        return ToolSpeed(limit, self.robot.tcp_jacobian)

    def to_pose(
        self,
        q: np.ndarray,
        v: np.ndarray,
        target: np.ndarray,
        tool_speed: float | None = None,
        via: np.ndarray | None = None,
    ) -> Trajectory:
        """From (q, v) to the TCP at the 4x4 ``target`` (keep-out under it) or at its half turn
        about the approach axis, whichever joints the slowest joint reaches soonest; with
        ``tool_speed`` [m/s] the TCP is never faster than that after the stop segment. With
        ``via`` (xyz [m]) the path first takes the TCP there, its orientation kept, without
        stopping; a via that cannot be reached is left out."""
        stop = self.stop(q, v)
        self.robot.set_keepout(target[:3, 3])
        if not self.robot.is_valid(stop.end):
            # the hand moved in under the arm: a keep-out around the arm would only trap it
            self.robot.set_keepout(None)
        goal = self.robot.ik(target, stop.end, half_turn=True, weights=1.0 / self.limits.velocity)
        if goal is None:
            raise PlanningError(f"no collision-free IK solution for the target at {np.round(target[:3, 3], 3)}")
        path = self._through(stop.end, via, goal) if via is not None else self.paths.plan(stop.end, goal)
        return stop.then(time_parameterize(path, self.limits, self.cfg.timing, self.tool(tool_speed)))

    def _through(self, start: np.ndarray, via: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """A path from ``start`` through the TCP at ``via`` (start's orientation) to ``goal``,
        or the direct one when no collision-free joints put the TCP there."""
        pose = self.robot.tcp(start).copy()
        pose[:3, 3] = via
        q_via = self.robot.ik(pose, start)
        if q_via is None:
            return self.paths.plan(start, goal)
        try:
            return np.vstack((self.paths.plan(start, q_via), self.paths.plan(q_via, goal)[1:]))
        except PlanningError:
            return self.paths.plan(start, goal)

    def to_joints(
        self,
        q: np.ndarray,
        v: np.ndarray,
        goal: np.ndarray,
        keepout: np.ndarray | None = None,
        tool_speed: float | None = None,
    ) -> Trajectory:
        """From (q, v) to the joint state ``goal``: home with the hand's keep-out lifted, or a
        waiting pose near the hand with the keep-out under ``keepout`` (xyz) kept; ``tool_speed``
        as for :meth:`to_pose`."""
        stop = self.stop(q, v)
        self.robot.set_keepout(keepout)
        if keepout is not None and not self.robot.is_valid(stop.end):
            self.robot.set_keepout(None)  # as in to_pose: the hand came in under the arm
        path = self.paths.plan(stop.end, np.asarray(goal, dtype=float))
        return stop.then(time_parameterize(path, self.limits, self.cfg.timing, self.tool(tool_speed)))
