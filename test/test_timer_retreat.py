"""Algorithm 7: moving_away_to_home once, retreat_delay after TRACKING was lost, whatever the order."""

from __future__ import annotations

import pytest

from handover.config import load
from handover.fsm import Event, State, StateMachine
from handover.timer import HandoverTiming, RetreatTimer

DELAY = load().timer.retreat_delay
PERIOD = load().timer.period


class Graph:
    """The FSM node and the timer node side by side, with /event and /state delivered in a
    chosen order (the two topics come from different nodes)."""

    def __init__(self, state_first: bool) -> None:
        self.fsm = StateMachine.from_config(reaching=True, keep_reaching=False)
        self.timer = RetreatTimer(DELAY)
        self.timing = HandoverTiming()
        self.state_first = state_first
        self.now = 0.0
        self.fired: list[float] = []
        self.figures: list[dict] = []
        self.timer.on_state(self.fsm.state, self.now)

    def send(self, event: Event) -> None:
        changed = self.fsm.handle(event)
        deliveries = [lambda: self._event(event)]
        if changed:
            state = self.fsm.state
            deliveries.insert(0 if self.state_first else 1, lambda: self.timer.on_state(state, self.now))
        for deliver in deliveries:
            deliver()

    def _event(self, event: Event) -> None:
        figure = self.timing.on_event(event, self.now)
        if figure:
            self.figures.append(figure)

    def run(self, seconds: float) -> None:
        """Advance the clock with the real timer's ticks."""
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + PERIOD, 9)
            event = self.timer.tick(self.now)
            if event is not None:
                self.fired.append(self.now)
                self.send(event)


def tracking(g: Graph) -> None:
    for e in (Event.START, Event.HAND_SEEN, Event.OBJECT_SEEN):
        g.send(e)
    assert g.fsm.state is State.TRACKING


@pytest.mark.parametrize("state_first", [True, False], ids=["state-then-event", "event-then-state"])
@pytest.mark.parametrize("loss", [Event.OBJECT_LOST, Event.HAND_LOST])
def test_fires_once_retreat_delay_after_tracking_is_lost(state_first, loss):
    g = Graph(state_first)
    tracking(g)
    g.run(0.3)
    g.send(loss)
    lost_at = g.now
    assert g.timer.cause is loss
    g.run(DELAY - 2 * PERIOD)
    assert g.fired == [], "fired before retreat_delay"
    g.run(5.0)
    assert g.fired == [pytest.approx(lost_at + DELAY)], "not exactly once"


@pytest.mark.parametrize("state_first", [True, False], ids=["state-then-event", "event-then-state"])
def test_does_not_fire_when_tracking_resumes(state_first):
    g = Graph(state_first)
    tracking(g)
    g.send(Event.OBJECT_LOST)
    g.run(DELAY / 2)
    g.send(Event.OBJECT_SEEN)  # back to TRACKING within the delay
    g.run(3 * DELAY)
    assert g.fired == []


@pytest.mark.parametrize("state_first", [True, False], ids=["state-then-event", "event-then-state"])
def test_re_arms_after_a_new_tracking(state_first):
    g = Graph(state_first)
    tracking(g)
    g.send(Event.OBJECT_LOST)
    first = g.now
    g.run(2 * DELAY)
    g.send(Event.OBJECT_SEEN)
    g.run(0.5)
    g.send(Event.HAND_LOST)
    second = g.now
    g.run(2 * DELAY)
    assert g.fired == [pytest.approx(first + DELAY), pytest.approx(second + DELAY)]


def test_not_armed_by_leaving_other_states():
    g = Graph(state_first=True)
    for e in (Event.START, Event.HAND_SEEN, Event.HAND_LOST):  # NO_OBJECT -> IDLE, never TRACKING
        g.send(e)
    g.run(3 * DELAY)
    assert g.fired == []


def test_stays_armed_from_no_object_to_idle_and_disarms_elsewhere():
    timer = RetreatTimer(DELAY)
    timer.on_state(State.TRACKING, 0.0)
    timer.on_state(State.NO_OBJECT, 0.1)
    timer.on_state(State.IDLE, 0.2)
    assert timer.tick(0.1 + DELAY) is Event.MOVING_AWAY_TO_HOME
    timer.on_state(State.TRACKING, 2.0)
    timer.on_state(State.NO_OBJECT, 2.1)
    timer.on_state(State.STOPPED, 2.2)
    assert timer.tick(10.0) is None


def test_timing_figures_of_a_cycle():
    g = Graph(state_first=True)
    g.send(Event.START)
    g.run(0.2)
    g.send(Event.HAND_SEEN)
    hand_seen = g.now
    g.run(0.5)
    g.send(Event.OBJECT_SEEN)
    g.run(0.1)
    g.send(Event.MOTION_STARTED)
    g.run(1.0)
    g.send(Event.HAND_MOVED)
    g.run(0.05)
    g.send(Event.MOTION_STARTED)  # a replan: no object_seen before it, no pose-computation figure
    g.run(2.0)
    for e in (Event.NEAR_TARGET, Event.TARGET_REACHED):
        g.send(e)
    g.run(3.0)
    g.send(Event.END)
    end = g.now
    pose, total = g.figures
    assert pose == {"cycle": 1, "figure": "pose_computation", "seconds": pytest.approx(0.1)}
    assert total["figure"] == "total" and total["seconds"] == pytest.approx(end - hand_seen)
    assert total["pose_computation"] == [pytest.approx(0.1)]
    assert (total["hand_moved"], total["moving_away_to_home"]) == (1, 0)
    # The next hand_seen opens cycle 2.
    g.send(Event.START)
    g.send(Event.HAND_SEEN)
    g.send(Event.END)
    assert g.figures[-1]["cycle"] == 2 and g.figures[-1]["seconds"] == 0.0


def test_retreats_are_counted_in_the_cycle():
    g = Graph(state_first=False)
    tracking(g)
    g.send(Event.OBJECT_LOST)
    g.run(2 * DELAY)
    g.send(Event.END)
    assert g.figures[-1]["moving_away_to_home"] == 1
