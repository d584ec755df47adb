"""The perception watchdog: whole handovers without ROS, perception cut mid-reach.

Runs on the motion tests' loop (strategy + simulated controller + FSM table); every command is
judged by the command checker, and the stop time is read from the controller's velocities.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_motion_strategies import BASE, DT, A, B, Loop

from handover.faults import FlakyPlanner, wants_flaky_planner
from handover.fsm import Event, State
from handover.motion.planner import MotionPlanner, PlanningError
from handover.motion.policy import make_policy
from handover.safety.commands import CommandChecker, stop_time

W = BASE.watchdog


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


class Watched:
    """A Loop fed with camera frames and boxes each tick, unless cut; all commands checked."""

    def __init__(self, planner: MotionPlanner, strategy: str = "reactive"):
        self.loop = Loop(planner, strategy=strategy)
        self.checker = CommandChecker(BASE, planner.robot.lower, planner.robot.upper)
        self.frames = self.boxes = True
        self.times: list[float] = []
        self.speeds: list[float] = []
        self.seen = 0
        apply = self.loop.apply

        def checked(actions):
            if actions.stop:
                self.checker.check(None, self.loop.now, self.loop.now)
            if actions.trajectory is not None:
                self.checker.check(actions.trajectory, actions.start, self.loop.now)
            apply(actions)

        self.loop.apply = checked

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            if self.frames:
                self.loop.policy.on_frame(self.loop.now)
            if self.boxes:
                self.loop.policy.on_perception(self.loop.now)
            self.loop.run(DT)
            self.times.append(self.loop.now)
            self.speeds.append(float(np.max(np.abs(self.loop.sim.state(self.loop.now)[1]))))
            if until is not None and until in self.loop.events[self.seen :]:
                return


def braked(commands: list) -> bool:
    """A stop went out among ``commands``: a braking trajectory ending at rest, or the empty one."""
    return any(c is None or (np.allclose(c.velocities[-1], 0.0) and c.duration < 0.5) for c in commands)


def start_moving(w: Watched, target: np.ndarray = A) -> None:
    w.run(0.1)
    w.loop.target(target)
    w.run(0.4)
    assert w.loop.fsm.state is State.MOVING and w.speeds[-1] > 0.1


def cut_and_measure(w: Watched, cut: str) -> tuple[float, float]:
    """Cut ``cut`` (frames or boxes) while MOVING; return (time to the event, stop time after it)."""
    t_cut = w.loop.now
    setattr(w, cut, False)
    n = len(w.loop.events)
    w.run(W.perception_timeout + 1.0)
    assert Event.PERCEPTION_STALE in w.loop.events[n:], f"no {Event.PERCEPTION_STALE} after the {cut} stopped"
    assert Event.TARGET_REACHED not in w.loop.events[n:], "the arm went on to the target blind"
    assert w.loop.fsm.state is State.MOVING, "the watchdog must change no state"
    t_event = t_cut + W.perception_timeout + DT  # ticks are DT apart: the event comes at the first stale tick
    stopped = stop_time(w.times, w.speeds, t_event, BASE.faults.stop_speed)
    assert stopped is not None
    return t_event - t_cut, stopped


@pytest.mark.parametrize("cut", ["boxes", "frames"])
def test_stale_perception_stops_the_arm_within_half_a_second_and_resumes(planner, cut):
    w = Watched(planner)
    start_moving(w)
    _, stopped = cut_and_measure(w, cut)
    assert stopped <= 0.5, f"the arm took {stopped:.2f} s to stop"
    assert w.speeds[-1] < BASE.faults.stop_speed
    setattr(w, cut, True)  # perception comes back: the handover resumes by itself
    w.seen = len(w.loop.events)
    w.run(8.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in w.loop.events[w.seen :]
    assert np.linalg.norm(w.loop.tcp_track[-1] - A[:3, 3]) < BASE.motion.target_reached
    assert w.checker.violations == [], w.checker.violations


def test_no_watchdog_stop_while_going_home(planner):
    """Only a motion toward the hand is stopped: a retreat home goes on without a camera."""
    w = Watched(planner)
    start_moving(w)
    w.loop.publish(Event.HAND_MOVED)
    w.loop.publish(Event.HAND_LOST)
    w.loop.publish(Event.MOVING_AWAY_TO_HOME)
    w.frames = w.boxes = False
    w.run(4.0)
    assert Event.PERCEPTION_STALE not in w.loop.events
    np.testing.assert_allclose(w.loop.sim.state(w.loop.now)[0], planner.robot.home, atol=BASE.motion.home_tolerance)


def test_reaching_ignores_boxes_but_not_the_camera(planner):
    """In REACHING perception updates are ignored (Algorithm 6: the arm hides the object), but a
    dead camera still stops the arm; in MOVING both count."""
    policy = make_policy(BASE, planner)
    policy.on_frame(10.0)
    policy.on_perception(9.0)
    late = 10.0 + 0.5 * W.frame_timeout
    policy.on_state(State.REACHING)
    assert policy.stale_perception(late) is None
    policy.on_state(State.MOVING)
    assert "perception" in policy.stale_perception(late)
    policy.on_state(State.REACHING)
    assert "camera" in policy.stale_perception(10.0 + 1.5 * W.frame_timeout)
    policy.on_state(State.TRACKING)
    assert policy.stale_perception(100.0) is None


def test_baseline_holds_then_goes_home_first_on_a_new_target(planner):
    w = Watched(planner, strategy="baseline")
    start_moving(w)
    w.boxes = False
    w.run(W.perception_timeout + 0.6)
    assert Event.PERCEPTION_STALE in w.loop.events
    w.boxes = True
    far = B
    w.loop.target(far)  # the hand moved while the arm was held: hand_moved (Algorithm 11)
    assert w.loop.events[-1] == Event.HAND_MOVED and w.loop.fsm.state is State.TRACKING
    k = len(w.loop.q_track)
    w.loop.target(far)
    w.run(12.0, until=Event.TARGET_REACHED)
    away = [np.max(np.abs(q - planner.robot.home)) for q in w.loop.q_track[k:]]
    assert min(away) <= BASE.motion.home_tolerance, "the held baseline did not return home first"
    assert w.checker.violations == [], w.checker.violations


def test_nothing_moves_before_start(planner):
    """A retreat request (or any event) before `start` commands nothing."""
    policy = make_policy(BASE, planner)
    policy.on_joint_state(planner.robot.home, np.zeros(7), 0.0)
    out = policy.on_event(Event.MOVING_AWAY_TO_HOME, 0.0)
    assert out.trajectory is None and not out.stop


def test_injected_planner_failures_and_delays(planner):
    failing = dataclasses.replace(BASE.faults, planner_failure_rate=1.0, planner_delay=0.25)
    slept: list[float] = []
    flaky = FlakyPlanner(planner, failing, sleep=slept.append)
    loop = Loop(flaky)
    loop.target(A)
    assert loop.events[-1] == Event.MOTION_FAILED and loop.commands == []
    assert slept == [0.25] and loop.fsm.state is State.TRACKING
    half = FlakyPlanner(planner, dataclasses.replace(BASE.faults, planner_failure_rate=0.5), sleep=slept.append)
    results = []
    for _ in range(40):
        try:
            half.to_joints(planner.robot.home, np.zeros(7), planner.robot.home)
            results.append(True)
        except PlanningError:
            results.append(False)
    assert 8 < sum(results) < 32
    assert wants_flaky_planner(failing) and not wants_flaky_planner(BASE.faults)
    cfg = dataclasses.replace(BASE, faults=failing)
    assert make_policy(cfg, planner).planner is planner, "the factory wraps no fault: the node does"


def test_a_slow_planner_sends_no_late_command(planner):
    """faults.planner_delay beyond motion.timing.command_lead (the fault table's planner_delay
    row broke limits: commands went out after their start and were spliced in late). Every
    command must start after it is sent, switches included, and the arm still reaches a hand
    that moved."""
    delay = 5 * BASE.motion.timing.command_lead
    loop = Loop(planner)

    def sleep(seconds: float) -> None:  # planning takes time on the loop's own clock
        loop.now += seconds

    slow = FlakyPlanner(planner, dataclasses.replace(BASE.faults, planner_delay=delay), sleep=sleep)
    loop.policy = make_policy(BASE, planner, clock=lambda: loop.now)
    loop.policy.planner = slow
    loop.policy.on_state(loop.fsm.state)
    loop.run(DT)
    checker = CommandChecker(BASE, planner.robot.lower, planner.robot.upper)
    late: list[float] = []
    apply = loop.apply

    def checked(actions):
        if actions.trajectory is not None:
            late.append(loop.now - actions.start)
            checker.check(actions.trajectory, actions.start, loop.now)
        apply(actions)

    loop.apply = checked
    loop.target(A)
    loop.run(1.0)
    assert loop.fsm.state is State.MOVING
    loop.publish(Event.HAND_MOVED)
    loop.target(B)  # a switch while moving fast
    loop.run(10.0, until=Event.TARGET_REACHED)
    assert len(late) >= 2 and max(late) <= 0.0, f"commands went out {max(late):.3f} s after their start"
    assert checker.violations == [], checker.violations
    assert Event.TARGET_REACHED in loop.events
    assert np.linalg.norm(loop.tcp_track[-1] - B[:3, 3]) < BASE.motion.target_reached


def test_a_clock_jump_is_not_a_silent_controller(planner):
    """Sim time jumped 0.28 s in an experiment run (the bag player starved on a saturated CPU):
    no tick ran in between, so the joint states were not missing, only not yet delivered. The
    arm must go on; joint states really missing for the timeout, tick after tick, still stop it."""
    w = Watched(planner)
    start_moving(w)
    w.loop.now += 1.5 * BASE.motion.joint_state_timeout  # the clock jumps: no tick, no joint state
    n = len(w.loop.commands)
    w.loop.apply(w.loop.policy.on_tick(w.loop.now))  # the tick comes before the queued joint states
    w.run(0.2)
    assert not braked(w.loop.commands[n:]), "a clock jump stopped the arm"
    assert w.loop.fsm.state is State.MOVING and w.speeds[-1] > 0.1
    w.loop.joint_states = False
    w.run(BASE.motion.joint_state_timeout + 0.05)
    assert braked(w.loop.commands[n:]), "silent joint states did not stop the arm"
    assert None not in w.loop.commands[n:], "a hard stop where a braking trajectory was known"
    w.run(0.5)
    assert w.speeds[-1] < BASE.faults.stop_speed, "the arm did not brake to a stand"


@pytest.mark.parametrize("hand_moved", [False, True], ids=["moving", "tracking"])
def test_the_arm_carries_on_when_joint_states_come_back(planner, hand_moved):
    """exp2 N-ball with occlusion: joint states went stale 3 s into the run, the arm stopped,
    and with the hand resting there was no new target: it stood still for 12 s and missed the
    mark. Back from a stop on stale joint states, the arm must go on to its target by itself;
    so too in TRACKING (hand_moved while the arm went on, and no target since: the hand hidden),
    where it used to stand while the FSM waited for it."""
    w = Watched(planner)
    start_moving(w)
    if hand_moved:
        w.loop.publish(Event.HAND_MOVED)
        assert w.loop.fsm.state is State.TRACKING
    w.loop.joint_states = False
    n = len(w.loop.commands)
    w.run(BASE.motion.joint_state_timeout + 0.1)
    assert braked(w.loop.commands[n:]), "no stop on stale joint states"
    w.loop.joint_states = True
    w.seen = len(w.loop.events)
    w.run(12.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in w.loop.events[w.seen :], "the arm did not carry on to the target"
    assert np.linalg.norm(w.loop.tcp_track[-1] - A[:3, 3]) < BASE.motion.target_reached
    assert w.checker.violations == [], w.checker.violations
