"""The arm commander: what the arm has been commanded, and how a new command is planned and sent.

:class:`ArmCommander` keeps the commands sent in a :class:`~handover.motion.timing.Splice`,
the simulated controller's own books (the commanded state, held at the end of the last), plans
from them and sends, and reports a plan that fails (a log line every time, ``motion_failed``
at most once per ``failure_period``).

Every command starts a lead after it is computed, from the state the running command will be in
then; until that instant the controller keeps playing the running one, and the joints heard
meanwhile are judged against it. The controller splices a
command in at its stamp, or on arrival if that is later; a command stamped with the time
planning began would be spliced in where the running command has moved on, a jump in velocity
that can break the limits (the stop segment brakes while the running command may still
accelerate). The lead is ``timing.command_lead``, or ``timing.lead_margin`` times the last
plan's duration when the planner is slower than that; a plan that still finishes after its own
start is made again, once, from a start the new lead ahead, so that no command is late. The
state planned from is always the commanded one, never a joint state that may be a few ticks old.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from handover.config import TimingConfig
from handover.fsm import Event
from handover.motion.actions import Actions
from handover.motion.planner import MotionPlanner, PlanningError
from handover.motion.robot import PandaRobot
from handover.motion.timing import Splice, Trajectory

Plan = Callable[[np.ndarray, np.ndarray], Trajectory]  # (q, v) at the command's start -> trajectory


class ArmCommander:
    """Plans from the commanded state, sends, and knows what the controller is playing.

    ``clock`` reads the time while planning (the node's clock); without one, planning takes no
    time (tests of the decisions alone)."""

    def __init__(
        self,
        planner: MotionPlanner,
        timing: TimingConfig,
        failure_period: float,
        clock: Callable[[], float] | None = None,
    ):
        self.planner, self.timing, self.failure_period, self.clock = planner, timing, failure_period, clock
        self._lead = timing.command_lead
        self.measured: np.ndarray | None = None  # the last joint positions heard
        self._v: np.ndarray | None = None
        self._stamp = -np.inf
        self._sent = Splice()  # those over before the last joint state heard are dropped
        self._last_failure = -np.inf

    @property
    def robot(self) -> PandaRobot:
        return self.planner.robot

    def on_joint_state(self, q: np.ndarray, v: np.ndarray, stamp: float) -> None:
        """The joints measured at ``stamp``; commands over by then are no longer needed."""
        self.measured, self._v, self._stamp = np.asarray(q, dtype=float), np.asarray(v, dtype=float), stamp
        self._sent.prune(stamp)

    def current(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The commanded joint positions and velocities at ``t``: the command in force then (a
        command sent ahead of its start leaves the one before it playing until that start),
        held at the end of the last one. Before any command known (the first, or after an empty
        stop) the controller is at rest or braking by itself: the measured joints, carried on
        along that braking to ``t``."""
        return self._sent.sample(t) or self.planner.stop(self.measured, self._v).sample(t - self._stamp)

    @property
    def commanded(self) -> bool:
        """What the controller plays is known (a command went out since the last forget)."""
        return bool(self._sent)

    def off_command(self) -> float:
        """How far [rad] the last joint state heard is from the commanded state at its
        measurement (the largest joint's gap); 0 when nothing commanded is known or heard. A
        controller that refused a command and stopped leaves the commanded state behind."""
        if not self._sent or self.measured is None:
            return 0.0
        return float(np.max(np.abs(self.measured - self.current(self._stamp)[0])))

    def moving(self, now: float) -> bool:
        """A command is still being played (or about to start)."""
        return now < self._sent.end

    def time(self, now: float) -> float:
        """The clock now; ``now`` without a clock (planning takes no time there)."""
        return now if self.clock is None else self.clock()

    def switch(self, now: float) -> float:
        """When a command computed at ``now`` takes over (the lead later)."""
        return now + self._lead

    def plan(self, now: float, plan: Plan) -> tuple[Trajectory, float]:
        """``plan`` from the commanded state at the switch time, and that time. Timed from the
        clock as planning begins, not from ``now`` (what the caller did since is not planning).
        The lead follows the planner's speed; a plan that ended after its start is made again
        once, from a start the longer lead ahead (the running command plays on meanwhile).
        PlanningError passes."""
        now = self.time(now)
        start = self.switch(now)
        traj = plan(*self.current(start))
        if self.clock is None:
            return traj, start
        finished = self._timed(now)
        if finished > start:  # late: once more, from a start the longer lead ahead
            now, start = finished, self.switch(finished)
            traj = plan(*self.current(start))
            self._timed(now)
        return traj, start

    def _timed(self, began: float) -> float:
        """The clock now; the lead becomes what a plan that began at ``began`` needed."""
        finished = self.clock()
        self._lead = max(self.timing.command_lead, self.timing.lead_margin * (finished - began))
        return finished

    def send(self, out: Actions, traj: Trajectory, start: float) -> None:
        """Command ``traj`` from ``start`` on."""
        self._sent.put(traj, start)
        out.trajectory, out.start = traj, start

    def brake(self, now: float, out: Actions) -> None:
        """Command a stop within the limits from where the running command is at the switch."""
        start = self.switch(now)
        self.send(out, self.planner.stop(*self.current(start)), start)

    def forget(self) -> None:
        """What the controller plays is no longer known (an empty command, joint states lost)."""
        self._sent.clear()

    def move(self, now: float, out: Actions, plan: Plan, what: str) -> bool:
        """Plan and send; True when sent. On failure a moving arm brakes from where the running
        command will be by the time the stop goes out, and the failure is reported."""
        try:
            traj, start = self.plan(now, plan)
        except PlanningError as err:
            if self.moving(now):
                self.brake(self.time(now), out)
            return self.refuse(now, out, f"cannot plan {what}: {err}")
        self.send(out, traj, start)
        return True

    def refuse(self, now: float, out: Actions, why: str) -> bool:
        """Report a motion not made: the log line every time, motion_failed at most once per
        ``failure_period`` (a target that cannot be reached arrives many times a second). False."""
        out.warnings.append(why)
        if now - self._last_failure >= self.failure_period:
            out.events.append(Event.MOTION_FAILED)
            self._last_failure = now
        return False
