"""The motion policy at franka_ros's rates and answers, without ROS: joint states at 30 Hz (the
franka_state_controller's and the merged /joint_states' rate) through a whole handover, the joint
history the occlusion node is drawn from, and a grasp the gripper reports empty."""

from __future__ import annotations

import numpy as np
import pytest
from test_motion_strategies import BASE, DT, A, Loop

from handover.fsm import Event, State
from handover.motion.planner import MotionPlanner
from handover.motion.timing import JointHistory
from handover.safety.commands import CommandChecker

FRANKA_RATE = 30.0  # [Hz]


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


class FrankaLoop(Loop):
    """The loop with joint states at 30 Hz, each arriving ``latency`` after it was sampled, and
    every command judged by the command checker."""

    def __init__(self, planner: MotionPlanner, latency: float = 0.002):
        self.latency, self.next_state = latency, 0.0
        self.checker = CommandChecker(BASE, planner.robot.lower, planner.robot.upper)
        self.history = JointHistory(BASE.motion.joint_history, BASE.inputs.time_jump)
        self.stale_frames = 0
        super().__init__(planner)

    def apply(self, actions) -> None:
        if actions.trajectory is not None:
            self.checker.check(actions.trajectory, actions.start, self.now)
        super().apply(actions)

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            self.now += DT
            q, v = self.sim.state(self.now)
            self.q_track.append(q)
            self.tcp_track.append(self.policy.robot.tcp(q)[:3, 3].copy())
            sampled = self.now - self.latency
            if self.joint_states and sampled >= self.next_state:
                self.next_state += 1.0 / FRANKA_RATE
                self.policy.on_joint_state(*self.sim.state(sampled), self.now)
                self.history.add(sampled, self.sim.state(sampled)[0], self.now)
            # a camera frame every tick: where the occlusion node would draw the arm
            if self.history.at(self.now, BASE.motion.joint_state_timeout) is None:
                self.stale_frames += 1
            self.apply(self.policy.on_tick(self.now))
            if until is not None and until in self.events:
                return


def test_a_whole_handover_with_joint_states_at_30_hz(planner):
    loop = FrankaLoop(planner, latency=0.01)
    loop.target(A)
    loop.run(10.0, until=Event.END)
    assert Event.END in loop.events, loop.events
    assert "joint states" not in " ".join(loop.events)
    assert loop.events.count(Event.MOTION_STARTED) == 1, "the watchdog stopped and restarted the arm"
    assert min(np.linalg.norm(p - A[:3, 3]) for p in loop.tcp_track) < BASE.motion.target_reached
    assert loop.checker.violations == [], loop.checker.violations
    assert loop.stale_frames == 0, "frames without a joint state to draw the arm from"


def test_the_joint_history_at_30_hz_draws_the_arm_where_it_is(planner):
    """A frame between two 30 Hz joint states gets the interpolated arm, within the distance the
    arm moves in one sample period."""
    loop = FrankaLoop(planner)
    loop.target(A)
    loop.run(0.8)
    assert np.max(np.abs(loop.sim.state(loop.now)[1])) > 0.1, "the arm should be moving"
    for t in np.arange(loop.now - 0.5, loop.now - 0.05, 0.0123):
        q = loop.history.at(t, BASE.motion.joint_state_timeout)
        err = np.max(np.abs(q - loop.sim.state(t)[0]))
        assert err < 0.01, f"interpolated arm {err:.4f} rad off at t={t:.3f}"


def test_a_grasp_that_holds_nothing_is_no_handover(planner):
    loop = FrankaLoop(planner)
    loop.target(A)
    loop.run(8.0, until=Event.TARGET_REACHED)
    loop.run(0.3)
    assert loop.policy.mode.name == "GRASPING"
    loop.apply(loop.policy.on_grasp_result(False, loop.now))
    assert loop.events[-1] == Event.GRASP_FAILED and loop.fsm.state is State.MOVING_DOWN
    loop.run(8.0)
    after = loop.events[loop.events.index(Event.GRASP_FAILED) :]
    assert Event.END not in after and Event.GRASPED not in after, "a failed grasp was reported as a handover"
    assert after[-1] == Event.START and loop.fsm.state is State.IDLE, after
    np.testing.assert_allclose(loop.sim.state(loop.now)[0], planner.robot.home, atol=BASE.motion.home_tolerance)


def test_a_grasp_that_holds_the_object_ends_the_handover_without_waiting_out_the_close_time(planner):
    loop = FrankaLoop(planner)
    loop.target(A)
    loop.run(8.0, until=Event.TARGET_REACHED)
    loop.run(0.3)  # the fingers close at 0.1 m/s onto the object
    answered = loop.now
    loop.apply(loop.policy.on_grasp_result(True, loop.now))
    loop.run(0.1, until=Event.GRASPED)
    assert Event.GRASPED in loop.events, f"still waiting {BASE.motion.gripper.close_time} s after the answer"
    assert loop.now - answered < 0.1
    loop.run(10.0, until=Event.END)
    assert Event.GRASP_FAILED not in loop.events and Event.END in loop.events
