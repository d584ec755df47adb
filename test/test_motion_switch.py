"""Trajectory switches keep the limits (issues 5 and 8): one test per root cause found.

- TOPP-RA keeps the limits at its grid points only; a detour's curved spline broke the
  acceleration limit between them (up to 1.24x on these paths before the rescaling).
- Sampled evenly, TOPP-RA's piecewise-constant path acceleration made the controller's cubic
  interpolation overshoot the acceleration limit between samples (1.08x median, 1.42x worst).
- A command computed at ``now`` reaches the controller later; stamped ``now`` it was spliced in
  where the running command had moved on (0.27 rad/s jumps in a graph run). Commands now start
  ``timing.command_lead`` ahead, from the commanded state then.
- A replan after a trajectory ended started from the last joint state (a few ticks old, still
  moving) instead of the commanded rest; after an empty stop, from a joint state the braking
  controller had left behind by the command's start.
- IK restarts drew from one generator shared by all calls: the same question got other answers.
- A command that reached the controller after its start (the way home after ``grasped``, in a
  loaded graph) was refused and the arm stopped, while the policy went on believing it played:
  waiting for the arm to arrive home, it never sent it there again (no ``end``). The joints
  leaving the commanded state now make the policy plan again from them.
- A command sent ahead of its start replaced the running one in the commander at once: joint
  states measured before that start were judged against it, and a moving arm under a slow
  planner (a long lead) looked off its command. The plan made again from the joint states then
  started where the controller was not, and was refused.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_motion_separation import PALM_UNDER_A, HandLoop
from test_motion_strategies import BASE, DT, A, B, Loop

from handover.fsm import Event, State
from handover.motion.controller import SimulatedController
from handover.motion.planner import MotionPlanner, densify
from handover.motion.policy import make_policy
from handover.motion.timing import Limits, time_parameterize
from handover.safety.commands import CommandChecker

M = BASE.motion
LIMITS = Limits.from_config(M)
SLACK = 1 + BASE.faults.limit_tolerance


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(M)


def checker(planner: MotionPlanner) -> CommandChecker:
    return CommandChecker(BASE, planner.robot.lower, planner.robot.upper)


def test_curved_paths_are_timed_inside_the_limits():
    rng = np.random.default_rng(0)
    home = np.asarray(M.home)
    for _ in range(20):
        corners = home + np.cumsum(rng.uniform(-0.5, 0.5, size=(4, 7)), axis=0)
        corners[0] = home
        path = densify(corners, M.planner.max_segment)
        traj = time_parameterize(path, LIMITS, M.timing)
        dv = np.diff(traj.velocities, axis=0) / np.diff(traj.times)[:, None]
        assert np.max(np.abs(dv) / LIMITS.acceleration) <= 1.0
        assert np.max(np.abs(traj.accelerations) / LIMITS.acceleration) <= 1.0
        assert np.max(np.abs(traj.velocities) / LIMITS.velocity) <= 1.0
        assert np.max(np.diff(traj.times)) <= M.timing.sample_period + 1e-12
        np.testing.assert_array_equal(traj.positions[[0, -1]], path[[0, -1]])


def test_a_straight_segment_is_not_slowed_down():
    """The rescaling only slows what breaks a limit: a line reaches a limit somewhere."""
    home = np.asarray(M.home)
    traj = time_parameterize(np.array([home, home + 0.4]), LIMITS, M.timing)
    dv = np.diff(traj.velocities, axis=0) / np.diff(traj.times)[:, None]
    reached = max(np.max(np.abs(traj.velocities) / LIMITS.velocity), np.max(np.abs(dv) / LIMITS.acceleration))
    assert reached > 0.97


def test_the_controllers_interpolation_keeps_the_acceleration_limit(planner):
    """What the arm does between the samples (cubic Hermite, as the controller plays them)."""
    rng = np.random.default_rng(4)
    first = planner.to_pose(np.asarray(M.home), np.zeros(7), A)
    replans = [planner.to_pose(*first.sample(t), B) for t in rng.uniform(0.1, first.duration, 4)]
    for traj in [first, *replans]:
        t = np.arange(0.0, traj.duration, 0.001)
        v = np.array([traj.sample(x)[1] for x in t])
        assert np.max(np.abs(np.diff(v, axis=0)) / 0.001 / LIMITS.acceleration) <= SLACK


def test_replans_along_a_running_trajectory_continue_it(planner):
    first = planner.to_pose(np.asarray(M.home), np.zeros(7), A)
    for t in np.linspace(0.05, first.duration - 0.05, 15):
        q, v = first.sample(t)
        replan = planner.to_pose(q, v, B)
        np.testing.assert_allclose(replan.positions[0], q, atol=1e-12)
        np.testing.assert_allclose(replan.velocities[0], v, atol=1e-12)
        c = checker(planner)
        c.check(first, 0.0)
        assert c.check(replan, t) == [], f"replan at t={t:.2f} s"


def test_the_checker_switches_a_late_command_on_arrival(planner):
    """Stamped at 0.3 s but arriving 50 ms later, the stop segment meets an arm that went on
    accelerating: the controller would jump."""
    first = planner.to_pose(np.asarray(M.home), np.zeros(7), A)
    replan = planner.to_pose(*first.sample(0.3), B)
    on_time, late = checker(planner), checker(planner)
    on_time.check(first, 0.0)
    late.check(first, 0.0)
    assert on_time.check(replan, 0.3, received=0.29) == []
    assert any("velocity jumps" in v for v in late.check(replan, 0.3, received=0.35))


def test_the_controller_plays_the_running_command_until_the_new_one_starts(planner):
    sim = SimulatedController(M, planner.robot.lower, planner.robot.upper)
    first = planner.to_pose(np.asarray(M.home), np.zeros(7), A)
    assert sim.command(first, 0.0, 0.0) is None
    replan = planner.to_pose(*first.sample(0.36), B)
    assert sim.command(replan, 0.36, 0.31) is None  # computed and sent ahead of its start
    np.testing.assert_allclose(sim.state(0.34)[1], first.sample(0.34)[1])
    np.testing.assert_allclose(sim.state(0.40)[1], replan.sample(0.04)[1])


class LateLoop(Loop):
    """Commands reach the controller ``delay`` after they were computed (planning, transport);
    the controller's velocity is recorded every tick."""

    def __init__(self, planner, delay: float = 0.7 * M.timing.command_lead):
        self.delay = delay
        self.queue: list = []
        self.velocities: list[np.ndarray] = []
        super().__init__(planner)

    def apply(self, actions) -> None:
        if actions.trajectory is not None:
            self.queue.append((self.now + self.delay, actions.trajectory, actions.start))
            actions.trajectory = None
        super().apply(actions)

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            for item in [i for i in self.queue if i[0] <= self.now + DT]:
                self.queue.remove(item)
                assert self.sim.command(item[1], item[2], item[0]) is None, "controller refused a command"
            super().run(DT)
            self.velocities.append(self.sim.state(self.now)[1])


def test_late_delivery_gives_the_arm_no_velocity_jump(planner):
    loop = LateLoop(planner)
    loop.target(A)
    loop.run(0.6)
    assert loop.fsm.state is State.MOVING
    loop.publish(Event.HAND_MOVED)
    loop.target(B)  # replanned while moving fast
    loop.run(1.0)
    dv = np.abs(np.diff(np.array(loop.velocities), axis=0)) / DT
    assert np.max(dv / LIMITS.acceleration) <= SLACK
    assert np.max(np.abs(loop.velocities[-40])) > 0.05, "the arm should be on its way to B"


def test_a_replan_while_the_controller_brakes_by_itself_continues_the_braking(planner):
    """Joint states stop mid-motion (a braking trajectory goes out; the arm is then planned
    from the joint states that come back), come back while it still brakes, and a new target
    arrives."""
    loop = LateLoop(planner, delay=0.0)
    loop.target(A)
    loop.run(0.5)
    loop.joint_states = False
    loop.run(M.joint_state_timeout)
    moving = np.max(np.abs(loop.velocities[-1]))
    loop.run(M.timing.command_lead + 0.05)  # the braking trajectory starts a lead after it is sent
    assert np.max(np.abs(loop.velocities[-1])) < moving, "stale joint states must brake the arm"
    loop.joint_states = True
    loop.run(0.03)
    assert np.max(np.abs(loop.velocities[-1])) > 0.05, "the arm should still be braking"
    loop.publish(Event.HAND_MOVED)
    loop.target(B)
    assert loop.queue, "a new command toward B"
    loop.run(0.5)
    dv = np.abs(np.diff(np.array(loop.velocities), axis=0)) / DT
    assert np.max(dv / LIMITS.acceleration) <= SLACK


def test_a_replan_after_the_end_starts_from_the_commanded_rest(planner):
    """The last joint state came 0.1 s before the end, still moving (fresh enough to plan)."""
    policy = make_policy(BASE, planner)
    for state in (State.IDLE, State.NO_OBJECT, State.TRACKING):
        policy.on_state(state)
    policy.on_joint_state(np.asarray(M.home), np.zeros(7), 0.0)
    out = policy.on_target(A, 0.0)
    policy.on_state(State.MOVING)
    end = out.start + out.trajectory.duration
    q, v = out.trajectory.sample(end - 0.1 - out.start)
    assert np.max(np.abs(v)) > 0.1
    policy.on_joint_state(q, v, end - 0.1)
    policy.on_state(State.TRACKING)  # hand_moved
    again = policy.on_target(B, end + 0.05)
    np.testing.assert_allclose(again.trajectory.velocities[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(again.trajectory.positions[0], out.trajectory.end, atol=1e-12)


def test_ik_gives_the_same_answer_whatever_was_asked_before(planner):
    robot = planner.robot
    far = np.asarray(robot.upper) - 0.1  # a seed the solver cannot start from: restarts decide
    first = robot.ik(B, far)
    robot.ik(A, np.asarray(robot.lower) + 0.1)
    assert first is not None
    np.testing.assert_array_equal(robot.ik(B, far), first)


class GraspLoop(HandLoop):
    """A handover at the fast profile with the separation monitor watching a hand resting under
    the object; the checker judges every command as the controller receives it, and the way
    home after ``grasped`` reaches the controller ``late`` [s] after its start."""

    def __init__(self, planner, late: float = 0.0):
        self.late, self.queue, self.refused = late, [], []
        self.checker = checker(planner)
        super().__init__(planner, lambda t: (PALM_UNDER_A, np.zeros(3)))

    def apply(self, actions) -> None:
        if actions.trajectory is not None:
            late = self.late if Event.GRASPED in actions.events else 0.0
            self.queue.append((max(self.now, actions.start + late), actions.trajectory, actions.start))
            self.commands.append(actions.trajectory)
            actions.trajectory = None
            self.deliver(self.now)
        super().apply(actions)

    def deliver(self, until: float) -> None:
        for item in [i for i in self.queue if i[0] <= until]:
            self.queue.remove(item)
            received, traj, start = item
            self.checker.check(traj, start, received)
            refused = self.sim.command(traj, start, received)
            if refused:
                self.refused.append(refused)

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            self.deliver(self.now + DT)
            super().run(DT)
            if until is not None and until in self.events:
                return


def test_a_grasp_at_the_fast_profile_with_the_monitor_on_goes_home_without_a_jump(planner):
    assert M.profile == "fast" and BASE.safety.separation.enabled
    loop = GraspLoop(planner)
    loop.target(A)
    loop.run(15.0, until=Event.END)
    assert Event.GRASPED in loop.events and Event.END in loop.events
    assert loop.policy.separation.verdict.tool_speed_limit is not None, "the hand was never near"
    assert loop.checker.violations == [] and loop.refused == []
    np.testing.assert_allclose(loop.sim.state(loop.now)[0], planner.robot.home, atol=M.home_tolerance)


def test_a_way_home_the_controller_refused_is_sent_again(planner):
    """Late by more than the acceleration allows in one sample period, the home command is
    refused and the arm stays where it grasped; the policy sends it home again."""
    loop = GraspLoop(planner, late=0.1)
    loop.target(A)
    loop.run(15.0, until=Event.END)
    assert Event.GRASPED in loop.events
    assert len(loop.refused) == 1 and "velocity jumps" in loop.refused[0]
    assert Event.END in loop.events, "the arm was left holding the object where it grasped"
    np.testing.assert_allclose(loop.sim.state(loop.now)[0], planner.robot.home, atol=M.home_tolerance)


class LaggingLoop(Loop):
    """Joint states reach the policy ``lag`` [s] after they were measured (transport, a busy
    node), stamped with their measurement; the policy's warnings are kept."""

    def __init__(self, planner, lag: float):
        self.lag, self.pending, self.warnings = lag, [], []
        super().__init__(planner)

    def apply(self, actions) -> None:
        self.warnings += actions.warnings
        super().apply(actions)

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            self.now += DT
            self.pending.append((self.now, *self.sim.state(self.now)))
            while self.pending and self.pending[0][0] <= self.now - self.lag:
                stamp, q, v = self.pending.pop(0)
                self.policy.on_joint_state(q, v, self.now, stamp)
            self.apply(self.policy.on_tick(self.now))


def test_joint_states_that_come_late_are_taken_at_their_stamps(planner):
    """A joint state heard 0.18 s after its measurement (within the watchdog's timeout), while
    the arm moves fast, is where the command was then: the arm is not taken for one its
    controller stopped, and the handover goes on without a replan from the joint states (which
    the controller would refuse). Taken at its arrival, it looks 0.15 rad behind the command."""
    loop = LaggingLoop(planner, lag=0.18)
    loop.run(0.2)  # the first joint states are heard
    loop.target(A)
    loop.run(8.0, until=Event.END)
    assert not [w for w in loop.warnings if "off its command" in w]
    assert Event.END in loop.events


def test_joints_heard_before_a_replan_starts_are_judged_against_the_command_still_playing(planner):
    """Planning takes 0.1 s (the lead grows to 0.15 s) and joint states come 50 ms late; the
    hand moves while the arm goes fast. The replan to B plays without a refusal and reaches B,
    with no replan from the joint states (the arm looked 0.17 rad off before), and the handover
    there completes."""
    loop = LaggingLoop(planner, lag=0.05)
    loop.policy.arm.clock = lambda: loop.now + 0.1
    loop.run(0.2)
    loop.target(A)
    loop.run(0.8)
    assert np.max(np.abs(loop.sim.state(loop.now)[1])) > 0.5, "the arm should be moving fast"
    loop.publish(Event.HAND_MOVED)
    loop.target(B)
    loop.run(6.0)
    assert not [w for w in loop.warnings if "off its command" in w]
    after = loop.events[loop.events.index(Event.HAND_MOVED) :]
    assert Event.TARGET_REACHED in after and Event.END in after, "the handover at B did not complete"
    np.testing.assert_array_equal(loop.policy.target, B)
