"""Whole handovers played without ROS: strategy + simulated controller + the FSM table."""

from __future__ import annotations

import numpy as np
import pytest

from handover import config
from handover.fsm import Event, State, StateMachine
from handover.motion.bench import top_down_grasp
from handover.motion.controller import SimulatedController
from handover.motion.planner import MotionPlanner
from handover.motion.policy import make_policy, retune

BASE = config.load()
DT = 0.01


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


class Loop:
    """The nodes' wiring in one process: events go to the FSM, its state back to the policy."""

    def __init__(
        self,
        planner: MotionPlanner,
        strategy: str = "reactive",
        keep_reaching: bool = False,
        values: dict | None = None,
    ):
        values = {"motion.strategy": strategy, "fsm.keep_reaching": keep_reaching, **(values or {})}
        self.cfg = cfg = config.with_values(BASE, values)
        self.policy = make_policy(cfg, planner)
        self.fsm = StateMachine.from_config(cfg.fsm.reaching, keep_reaching)
        self.sim = SimulatedController(cfg.motion, planner.robot.lower, planner.robot.upper)
        self.now, self.events, self.commands, self.gripper = 0.0, [], [], []
        self.joint_states = True
        self.tcp_track: list[np.ndarray] = []
        self.q_track: list[np.ndarray] = []
        for event in (Event.START, Event.HAND_SEEN, Event.OBJECT_SEEN):
            self.publish(event)
        self.run(DT)  # the first joint state

    def publish(self, event) -> None:
        self.events.append(str(event))
        if isinstance(event, Event) and self.fsm.handle(event):
            self.policy.on_state(self.fsm.state)
        if isinstance(event, Event):
            self.apply(self.policy.on_event(event, self.now))

    def apply(self, actions) -> None:
        if actions.stop:
            self.sim.command(None, self.now, self.now)
            self.commands.append(None)
        if actions.trajectory is not None:
            assert self.sim.command(actions.trajectory, actions.start, self.now) is None, "controller refused a command"
            self.commands.append(actions.trajectory)
        if actions.gripper is not None:
            self.sim.grip(actions.gripper, self.now)
            self.gripper.append(actions.gripper)
        for event in actions.events:
            self.publish(event)

    def target(self, pose: np.ndarray) -> None:
        self.apply(self.policy.on_target(pose, self.now))

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            self.now += DT
            q, v = self.sim.state(self.now)
            self.q_track.append(q)
            self.tcp_track.append(self.policy.robot.tcp(q)[:3, 3].copy())
            if self.joint_states:
                self.policy.on_joint_state(q, v, self.now)
            self.apply(self.policy.on_tick(self.now))
            if until is not None and until in self.events:
                return


A = top_down_grasp(np.array([0.5, 0.15, 0.2]), 0.0)
B = top_down_grasp(np.array([0.45, -0.15, 0.25]), 0.3)


def test_reactive_handover_reaches_grasps_and_returns_home(planner):
    loop = Loop(planner)
    loop.target(A)
    assert loop.events[-1] == Event.MOTION_STARTED and loop.fsm.state is State.MOVING
    loop.run(8.0, until=Event.END)
    told = (Event.NEAR_TARGET, Event.TARGET_REACHED, Event.GRASPED, Event.END, Event.START)
    order = [e for e in loop.events if e in told]
    assert order[-5:] == [Event.NEAR_TARGET, Event.TARGET_REACHED, Event.GRASPED, Event.END, Event.START]
    i = loop.events.index(Event.TARGET_REACHED)
    assert min(np.linalg.norm(p - A[:3, 3]) for p in loop.tcp_track) < BASE.motion.target_reached
    assert loop.gripper[-1] == BASE.motion.gripper.closed_width  # the hand closed
    assert i < len(loop.events) and loop.fsm.state is State.IDLE
    np.testing.assert_allclose(loop.sim.state(loop.now)[0], planner.robot.home, atol=BASE.motion.home_tolerance)


def test_target_reached_is_a_distance_not_per_axis(planner):
    """The original fired when every signed per-axis difference was below the tolerance."""
    loop = Loop(planner)
    loop.target(A)
    loop.run(8.0, until=Event.TARGET_REACHED)
    i = len(loop.tcp_track) - 1
    assert np.linalg.norm(loop.tcp_track[i] - A[:3, 3]) < BASE.motion.target_reached
    assert all(np.linalg.norm(p - A[:3, 3]) >= BASE.motion.target_reached for p in loop.tcp_track[:i])


def redirect(loop: Loop) -> int:
    """Start to A, and halfway there the hand moves to B (hand_moved, new target)."""
    loop.target(A)
    loop.run(0.6)
    assert loop.fsm.state is State.MOVING
    loop.publish(Event.HAND_MOVED)
    loop.target(B)
    return len(loop.q_track)


def test_reactive_replans_from_where_the_arm_is(planner):
    loop = Loop(planner)
    k = redirect(loop)
    assert loop.events.count(Event.MOTION_STARTED) == 2
    loop.run(8.0, until=Event.TARGET_REACHED)
    assert np.linalg.norm(loop.tcp_track[-1] - B[:3, 3]) < BASE.motion.target_reached
    away = [np.max(np.abs(q - planner.robot.home)) for q in loop.q_track[k:]]
    assert min(away) > 0.1, "the reactive arm went back home before the new target"


def test_baseline_goes_home_before_the_new_target(planner):
    loop = Loop(planner, strategy="baseline")
    k = redirect(loop)
    loop.run(12.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in loop.events
    assert np.linalg.norm(loop.tcp_track[-1] - B[:3, 3]) < BASE.motion.target_reached
    away = [np.max(np.abs(q - planner.robot.home)) for q in loop.q_track[k:]]
    assert min(away) <= BASE.motion.home_tolerance, "the baseline did not return home first"


def test_baseline_sends_hand_moved_beyond_its_threshold(planner):
    loop = Loop(planner, strategy="baseline")
    loop.target(A)
    loop.run(0.3)
    near = A.copy()
    near[0, 3] += 0.5 * BASE.motion.baseline.replan_thr
    loop.target(near)
    assert Event.HAND_MOVED not in loop.events
    far = A.copy()
    far[0, 3] += 1.5 * BASE.motion.baseline.replan_thr
    loop.target(far)
    assert loop.events[-1] == Event.HAND_MOVED and loop.fsm.state is State.TRACKING


def test_keep_reaching_does_not_grasp(planner):
    loop = Loop(planner, keep_reaching=True)
    loop.target(A)
    loop.run(8.0, until=Event.TARGET_REACHED)
    loop.run(2.0)
    assert loop.fsm.state is State.TRACKING and Event.END not in loop.events
    assert BASE.motion.gripper.closed_width not in loop.gripper
    loop.target(A)  # the hand has not moved: no new motion
    assert loop.events.count(Event.MOTION_STARTED) == 1
    loop.target(B)
    loop.run(8.0, until=Event.MOTION_STARTED)
    assert loop.events.count(Event.MOTION_STARTED) == 2


def test_keep_reaching_waits_above_the_target_and_grasp_mode_at_it(planner):
    hover = BASE.motion.hover
    assert hover > BASE.motion.target_reached
    for keep_reaching, above in ((True, hover), (False, 0.0)):
        loop = Loop(planner, keep_reaching=keep_reaching)
        loop.target(A)
        loop.run(8.0, until=Event.TARGET_REACHED)
        assert Event.TARGET_REACHED in loop.events
        np.testing.assert_allclose(loop.tcp_track[-1], A[:3, 3] + [0.0, 0.0, above], atol=BASE.motion.target_reached)


def test_moving_away_heads_home_and_a_target_redirects_it(planner):
    loop = Loop(planner)
    loop.target(A)
    loop.run(0.8)
    loop.publish(Event.HAND_MOVED)
    loop.publish(Event.HAND_LOST)  # TRACKING was left, IDLE a second later: the retreat timer fires
    assert loop.fsm.state is State.IDLE
    loop.publish(Event.MOVING_AWAY_TO_HOME)
    assert loop.commands[-1] is not None
    np.testing.assert_allclose(loop.commands[-1].end, planner.robot.home, atol=1e-9)
    loop.run(0.3)
    loop.publish(Event.HAND_SEEN)
    loop.publish(Event.OBJECT_SEEN)
    loop.target(B)  # Algorithm 9: redirected on the way home
    assert loop.events[-1] == Event.MOTION_STARTED
    np.testing.assert_allclose(planner.robot.tcp(loop.commands[-1].end)[:3, 3], B[:3, 3], atol=1e-3)


def test_unreachable_target_reports_and_does_not_move(planner):
    loop = Loop(planner)
    loop.target(top_down_grasp(np.array([1.6, 0.0, 0.3]), 0.0))
    assert loop.events[-1] == Event.MOTION_FAILED and loop.commands == []
    assert loop.fsm.state is State.TRACKING
    loop.run(0.5)
    np.testing.assert_array_equal(loop.sim.state(loop.now)[0], planner.robot.home)


def test_stale_joint_states_stop_the_arm_and_block_planning(planner):
    loop = Loop(planner)
    loop.target(A)
    loop.run(0.5)
    loop.joint_states = False
    loop.run(BASE.motion.joint_state_timeout + 0.1)
    last = loop.commands[-1]
    assert last is not None, "a hard stop where a braking trajectory from the commanded state was known"
    assert np.allclose(last.velocities[-1], 0.0), "no stop was sent when the joint states went stale"
    loop.run(0.5)
    _, v = loop.sim.state(loop.now)
    assert np.all(v == 0.0)
    sent = len(loop.commands)
    loop.publish(Event.HAND_MOVED)
    loop.target(B)
    assert len(loop.commands) == sent and loop.events[-1] == Event.MOTION_FAILED


def test_missing_joint_states_never_plan(planner):
    loop = Loop(planner)
    loop.policy = make_policy(BASE, planner)  # a fresh policy that never heard a joint state
    loop.policy.on_state(State.TRACKING)
    loop.target(A)
    assert loop.commands == [] and loop.events[-1] == Event.MOTION_FAILED


def test_a_target_that_moved_on_before_moving_arrives_is_taken(planner):
    """motion_started is out, /state still says TRACKING: a target within reactive_thr of the
    one taken is not a change, a farther one (the pose planner's last, which it will compare the
    hand with in MOVING) is planned to at once."""
    loop = Loop(planner)
    policy = loop.policy  # its state is not told of MOVING: the /state message is still on its way
    assert Event.MOTION_STARTED in policy.on_target(A, loop.now).events
    near = A.copy()
    near[0, 3] += 0.5 * BASE.motion.reactive.replan_thr
    assert policy.on_target(near, loop.now).trajectory is None
    far = A.copy()
    far[0, 3] += 2 * BASE.motion.reactive.replan_thr
    out = policy.on_target(far, loop.now)
    assert out.trajectory is not None and Event.MOTION_STARTED in out.events
    np.testing.assert_allclose(policy.target, far)


def descend_then(loop: Loop, pose: np.ndarray, closing: bool = False) -> tuple[int, int]:
    """To A; in the descent (REACHING) or, with ``closing``, while the hand closes, a target at
    ``pose`` arrives (the pose planner: the hand moved more than reactive_thr, or not). The
    numbers of events and of arm samples before it."""
    loop.target(A)
    loop.run(8.0, until=Event.TARGET_REACHED if closing else Event.NEAR_TARGET)
    assert loop.fsm.state is (State.MOVING_DOWN if closing else State.REACHING)
    if closing:
        loop.run(0.5 * BASE.motion.gripper.close_time)
        assert loop.gripper[-1] == BASE.motion.gripper.closed_width
    k = len(loop.events), len(loop.q_track)
    loop.target(pose)
    return k


@pytest.mark.parametrize("closing", [False, True], ids=["descent", "closing"])
def test_reactive_grasp_yields_to_a_hand_that_moves(planner, closing):
    loop = Loop(planner)
    k, q = descend_then(loop, B, closing)
    assert loop.events[k:] == [Event.HAND_MOVED, Event.MOTION_STARTED] and loop.fsm.state is State.MOVING
    assert loop.gripper[-1] == BASE.motion.gripper.open_width  # open again (or never closed)
    assert loop.gripper.count(BASE.motion.gripper.closed_width) == int(closing)
    del loop.events[:]  # the target_reached at A, when closing
    loop.run(8.0, until=Event.TARGET_REACHED)
    assert Event.GRASPED not in loop.events and Event.END not in loop.events
    assert np.linalg.norm(loop.tcp_track[-1] - B[:3, 3]) < BASE.motion.target_reached
    away = [np.max(np.abs(x - planner.robot.home)) for x in loop.q_track[q:]]
    assert min(away) > 0.1, "the arm went home before following the hand"


@pytest.mark.parametrize("lift", [0.0, BASE.motion.reactive.yield_lift], ids=["straight", "lifted"])
def test_a_grasp_given_up_lifts_the_open_fingers_off_the_palm_before_it_follows(planner, lift):
    """The hand leaves from under the open fingers toward B: with ``yield_lift`` the tool rises
    by it before it has moved 2 cm sideways, and still arrives at B; straight to B it does not
    (B is 5 cm higher than A, 0.3 m away)."""
    loop = Loop(planner, values={"motion.reactive.yield_lift": lift})
    _, q = descend_then(loop, B, closing=True)
    del loop.events[:]  # the target_reached at A
    loop.run(8.0, until=Event.TARGET_REACHED)
    track = np.array(loop.tcp_track[q:])
    aside = np.linalg.norm(track[:, :2] - track[0, :2], axis=1)
    rise = track[np.argmax(aside > 0.02), 2] - track[0, 2]
    assert np.linalg.norm(track[-1] - B[:3, 3]) < BASE.motion.target_reached
    if lift:
        assert rise >= lift - BASE.motion.target_reached
    else:
        assert rise < 0.5 * BASE.motion.reactive.yield_lift


def test_reactive_grasp_completes_for_a_hand_that_stays(planner):
    loop = Loop(planner)
    still = A.copy()
    still[0, 3] += 0.5 * BASE.motion.reactive.replan_thr  # within the threshold: the same pose
    k, _ = descend_then(loop, still)
    loop.run(8.0, until=Event.END)
    assert Event.HAND_MOVED not in loop.events[k:] and loop.events.count(Event.MOTION_STARTED) == 1
    assert loop.events.index(Event.GRASPED) < loop.events.index(Event.END)
    assert loop.gripper[-1] == BASE.motion.gripper.closed_width


@pytest.mark.parametrize("how", ["baseline", "yield_grasp off"])
def test_without_yielding_the_grasp_ignores_the_hand_as_in_the_thesis(planner, how):
    loop = Loop(planner, strategy="baseline" if how == "baseline" else "reactive")
    if how != "baseline":
        cfg = config.with_values(BASE, {"motion.reactive.yield_grasp": False})
        loop.policy.strategy = make_policy(cfg, planner).strategy
    k, _ = descend_then(loop, B)
    loop.run(8.0, until=Event.END)
    assert Event.HAND_MOVED not in loop.events[k:] and loop.events.count(Event.MOTION_STARTED) == 1
    assert Event.GRASPED in loop.events and loop.gripper[-1] == BASE.motion.gripper.closed_width


def test_retuned_replan_thr_applies_to_the_next_target(planner):
    """A lab raising the baseline's replan_thr live: a move that was hand_moved no longer is."""
    loop = Loop(planner, strategy="baseline")
    loop.target(A)
    loop.run(0.3)
    thr = BASE.motion.baseline.replan_thr
    retune(loop.policy, config.with_values(loop.cfg, {"motion.baseline.replan_thr": 2 * thr}))
    moved = A.copy()
    moved[0, 3] += 1.5 * thr
    loop.target(moved)
    assert Event.HAND_MOVED not in loop.events and loop.fsm.state is State.MOVING


def test_retuned_speed_scaling_slows_the_next_plan():
    """Half the velocity and acceleration scaling, set live: the same plan from home takes longer."""
    planner = MotionPlanner(BASE.motion)  # retuning sets the planner's limits: not the shared one
    off = {"safety.separation.enabled": False}  # the profile's own limits, no tool speed limit
    before = Loop(planner, values=off).policy.on_target(A, DT).trajectory.duration
    profile = f"motion.profiles.{BASE.motion.profile}"
    scaling = getattr(BASE.motion.profiles, BASE.motion.profile)
    slow = {
        f"{profile}.velocity_scaling": scaling.velocity_scaling / 2,
        f"{profile}.acceleration_scaling": scaling.acceleration_scaling / 2,
    }
    loop = Loop(planner, values=off)
    retune(loop.policy, config.with_values(loop.cfg, slow))
    after = loop.policy.on_target(A, DT).trajectory.duration
    assert after > 1.5 * before
