"""Property test of the state machine and the motion policies over random event sequences.

Hypothesis drives what the outside world can do to the motion side: the perception and timer
events (in any order, at any time), targets (reachable or not), time passing, perception and
camera cut and restored. The motion events (motion_started, near_target, target_reached, end)
come only from the policy, as in the graph. Whatever the sequence:
- every state change is an edge of SPEC 3 (for the variant in use) and every state is one of SPEC 3's;
- the FSM is never MOVING while the policy has no target;
- no command (trajectory, stop, gripper) goes out while STOPPED;
- every command keeps the joint, velocity and acceleration limits (the command checker).
The examples are fixed (test/conftest.py's ci profile: 100 of them), and so are the plans: IK
restarts and OMPL are seeded, and nothing depends on the wall clock.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_faults_watchdog import Watched
from test_motion_strategies import BASE, A, B

from handover.config import FsmConfig
from handover.fsm import Event, State, StateMachine
from handover.motion.bench import top_down_grasp
from handover.motion.planner import MotionPlanner
from handover.motion.policy import make_policy

S, E = State, Event
SPEC_STATES = {S.STOPPED, S.IDLE, S.NO_OBJECT, S.TRACKING, S.MOVING, S.REACHING, S.MOVING_DOWN}
# SPEC 3, written out from its text (not from fsm.py): (from, event, to)
SPEC_EDGES = {
    (S.STOPPED, E.START, S.IDLE),
    (S.IDLE, E.HAND_SEEN, S.NO_OBJECT),
    (S.NO_OBJECT, E.HAND_LOST, S.IDLE),
    (S.NO_OBJECT, E.OBJECT_SEEN, S.TRACKING),
    (S.TRACKING, E.OBJECT_LOST, S.NO_OBJECT),
    (S.TRACKING, E.HAND_LOST, S.IDLE),
    (S.TRACKING, E.MOTION_STARTED, S.MOVING),
    (S.MOVING, E.HAND_MOVED, S.TRACKING),
    (S.MOVING, E.TARGET_REACHED, S.MOVING_DOWN),
    (S.MOVING_DOWN, E.START, S.IDLE),
    (S.MOVING_DOWN, E.HAND_MOVED, S.TRACKING),  # the closing yields to the hand
}
# "advance": what moves a handover on from each state (a hand appears, an object is seen, ...)
ADVANCE = {S.STOPPED: E.START, S.IDLE: E.HAND_SEEN, S.NO_OBJECT: E.OBJECT_SEEN, S.MOVING_DOWN: E.START}
REACHING_EDGES = {
    (S.MOVING, E.NEAR_TARGET, S.REACHING),
    (S.REACHING, E.TARGET_REACHED, S.MOVING_DOWN),
    (S.REACHING, E.HAND_MOVED, S.TRACKING),  # the descent yields to the hand
}
OUTSIDE_EVENTS = [E.START, E.HAND_SEEN, E.HAND_LOST, E.OBJECT_SEEN, E.OBJECT_LOST, E.HAND_MOVED, E.MOVING_AWAY_TO_HOME]
TARGETS = [A, B, top_down_grasp(np.array([1.6, 0.0, 0.3]), 0.0)]  # the last one is out of reach

ops = st.lists(
    st.one_of(
        st.tuples(st.just("event"), st.sampled_from(OUTSIDE_EVENTS)),
        st.tuples(st.just("target"), st.integers(0, len(TARGETS) - 1)),
        st.tuples(st.just("wait"), st.sampled_from([0.05, 0.3, 0.8, 3.0])),
        st.tuples(st.just("cut"), st.sampled_from(["frames", "boxes"])),
        *[st.tuples(st.just("advance"), st.integers(0, 1))] * 4,  # the next step of a handover, often
    ),
    min_size=8,
    max_size=30,
)


def allowed(reaching: bool, keep_reaching: bool) -> set[tuple[State, Event, State]]:
    edges = SPEC_EDGES | (REACHING_EDGES if reaching else set())
    if keep_reaching:  # experiments 2 and 3: target_reached goes back to TRACKING
        edges = {(a, e, S.TRACKING if e is E.TARGET_REACHED else b) for a, e, b in edges}
    return edges


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


@pytest.mark.parametrize("strategy", ["reactive", "baseline"])
@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # examples: test/conftest.py
@given(sequence=ops, reaching=st.booleans(), keep_reaching=st.booleans())
def test_random_sequences_stay_inside_spec(planner, strategy, sequence, reaching, keep_reaching):
    w = Watched(planner, strategy=strategy)
    loop = w.loop
    cfg = dataclasses.replace(BASE, fsm=FsmConfig(reaching, keep_reaching))
    loop.policy = make_policy(cfg, planner)  # a fresh start: STOPPED, nothing heard yet
    fsm = loop.fsm = StateMachine.from_config(reaching, keep_reaching)
    edges = allowed(reaching, keep_reaching)
    handle = fsm.handle

    def checked_handle(event):
        before = fsm.state
        changed = handle(event)
        assert not changed or (before, event, fsm.state) in edges, f"{before} -{event}-> {fsm.state} is not in SPEC 3"
        return changed

    fsm.handle = checked_handle
    apply = loop.apply

    def checked_apply(actions):
        command = actions.trajectory is not None or actions.stop or actions.gripper is not None
        assert not (command and fsm.state is S.STOPPED), "a command while STOPPED"
        apply(actions)

    loop.apply = checked_apply
    w.run(0.05)
    for kind, arg in sequence:
        if kind == "event":
            loop.publish(arg)
        elif kind == "target":
            loop.target(TARGETS[arg])
        elif kind == "wait":
            w.run(arg)
        elif kind == "advance" and fsm.state is S.TRACKING:
            loop.target(TARGETS[arg])
        elif kind == "advance" and fsm.state in ADVANCE:
            loop.publish(ADVANCE[fsm.state])
        elif kind == "advance":
            w.run(0.3)
        else:
            setattr(w, arg, not getattr(w, arg))
        assert fsm.state in SPEC_STATES
        assert not (fsm.state is S.MOVING and loop.policy.target is None), "MOVING without a target"
        assert w.checker.violations == [], w.checker.violations
