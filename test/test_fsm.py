"""The state machine against SPEC 3, written out here independently of the implementation."""

import itertools

import pytest

from handover import config
from handover.fsm import NOTICES, Event, State, StateMachine, parse_event, transition_table

S, E = State, Event

ALGORITHM_1 = {
    (S.STOPPED, E.START): S.IDLE,
    (S.IDLE, E.HAND_SEEN): S.NO_OBJECT,
    (S.NO_OBJECT, E.HAND_LOST): S.IDLE,
    (S.NO_OBJECT, E.OBJECT_SEEN): S.TRACKING,
    (S.TRACKING, E.OBJECT_LOST): S.NO_OBJECT,
    (S.TRACKING, E.HAND_LOST): S.IDLE,
    (S.TRACKING, E.MOTION_STARTED): S.MOVING,
    (S.MOVING, E.HAND_MOVED): S.TRACKING,
    (S.MOVING, E.TARGET_REACHED): S.MOVING_DOWN,
    (S.MOVING_DOWN, E.START): S.IDLE,
    (S.MOVING_DOWN, E.HAND_MOVED): S.TRACKING,  # the closing yields to the hand
}
# The package's one edge beyond the thesis: no robot answers -> STOPPED, from anywhere.
ALGORITHM_1 |= {(state, E.ROBOT_UNAVAILABLE): S.STOPPED for state in State if state is not S.STOPPED}
ALGORITHM_6 = ALGORITHM_1 | {
    (S.MOVING, E.NEAR_TARGET): S.REACHING,
    (S.REACHING, E.TARGET_REACHED): S.MOVING_DOWN,
    (S.REACHING, E.HAND_MOVED): S.TRACKING,  # the descent yields to the hand
}
KEEP_REACHING_1 = ALGORITHM_1 | {(S.MOVING, E.TARGET_REACHED): S.TRACKING}
KEEP_REACHING_6 = ALGORITHM_6 | {
    (S.MOVING, E.TARGET_REACHED): S.TRACKING,
    (S.REACHING, E.TARGET_REACHED): S.TRACKING,
}
VARIANTS = {
    (False, False): ALGORITHM_1,
    (True, False): ALGORITHM_6,
    (False, True): KEEP_REACHING_1,
    (True, True): KEEP_REACHING_6,
}


@pytest.mark.parametrize(("reaching", "keep_reaching"), list(VARIANTS))
@pytest.mark.parametrize(("state", "event"), list(itertools.product(State, Event)))
def test_every_state_event_pair(reaching, keep_reaching, state, event):
    """Listed pairs move to their target state; every other pair leaves the state unchanged."""
    machine = StateMachine(transition_table(reaching, keep_reaching), state)
    expected = VARIANTS[(reaching, keep_reaching)].get((state, event), state)
    changed = machine.handle(event)
    assert machine.state is expected
    assert changed == (expected is not state)


def test_notices_change_no_state_in_any_variant():
    """motion_failed, perception_stale, target_unreachable: SPEC 3 has no edge for them."""
    for table in VARIANTS.values():
        assert not any(event in NOTICES for _, event in table)


def test_starts_stopped_and_runs_a_grasp_cycle():
    machine = StateMachine.from_config(reaching=True, keep_reaching=False)
    assert machine.state is S.STOPPED
    events = [
        "start",
        "hand_seen",
        "object_seen",
        "motion_started",
        "hand_moved",
        "motion_started",
        "near_target",
        "hand_lost",
        "object_lost",
        "target_reached",
        "end",
        "start",
    ]
    visited = []
    for text in events:
        if machine.handle(parse_event(text)):
            visited.append(machine.state)
    # hand_lost / object_lost in REACHING are ignored: perception is not trusted that close.
    assert visited == [
        S.IDLE,
        S.NO_OBJECT,
        S.TRACKING,
        S.MOVING,
        S.TRACKING,
        S.MOVING,
        S.REACHING,
        S.MOVING_DOWN,
        S.IDLE,
    ]


def test_keep_reaching_never_grasps():
    machine = StateMachine.from_config(reaching=True, keep_reaching=True)
    for text in ["start", "hand_seen", "object_seen", "motion_started", "near_target", "target_reached"]:
        machine.handle(parse_event(text))
    assert machine.state is S.TRACKING
    assert S.MOVING_DOWN not in transition_table(True, True).values()


@pytest.mark.parametrize("text", ["", "START", "hand seen", "bogus", "target-reached"])
def test_unknown_event_text_is_refused(text):
    assert parse_event(text) is None


def test_event_text_tolerates_whitespace():
    assert parse_event(" hand_seen\n") is E.HAND_SEEN


def test_package_config_loads_and_rejects_typos(tmp_path):
    cfg = config.load()
    assert cfg.fsm.reaching is True and cfg.fsm.keep_reaching is False
    assert cfg.timer.retreat_delay == 1.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(config.default_path().read_text().replace("keep_reaching:", "keep_reachin:"))
    with pytest.raises(config.ConfigError, match="keep_reachin"):
        config.load(bad)
