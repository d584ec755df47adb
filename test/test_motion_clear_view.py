"""The clear view in the motion policy: in keep_reaching, the arm that reached the hand
waits where the camera sees the hand, and stays there while the hand does not move; a hold on
stale perception backs off to such a standoff."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pytest
from evaluation_records import small_hand
from test_motion_strategies import BASE, DT, Loop
from test_motion_waiting import ARM, CAMERA, LAB_CAMERA, _hand_at

from handover import config
from handover.fsm import Event, State
from handover.motion import clear_view as clear_view_module
from handover.motion.planner import MotionPlanner
from handover.motion.policy import make_policy
from handover.motion.waiting import HandView, least_occluding
from handover.safety.arm import ArmGeometry
from handover.safety.person import hand_spheres

if TYPE_CHECKING:  # imported where used: at module level pytest would collect its tests here too
    from test_faults_watchdog import Watched

ON = config.with_values(BASE, {"motion.clear_view.after_reach": True, "fsm.keep_reaching": True})


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


def _view(mark: str) -> tuple[np.ndarray, HandView]:
    """The target at a mark and the hand's keypoints there: a ring on the palm disc's edge."""
    target, mask = _hand_at(mark)
    v, u = np.nonzero(mask)
    centre, radius = np.array([u.mean(), v.mean()]), (u.max() - u.min()) / 2
    ring = [centre + radius * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 21)[:-1]]
    return target, HandView(np.array([*ring, centre]), LAB_CAMERA, CAMERA)


def _loop(planner: MotionPlanner, view: HandView, clock: Callable[[], float] | None = None) -> Loop:
    loop = Loop(planner, keep_reaching=True)
    loop.policy = make_policy(ON, planner, clock)
    loop.policy.on_state(loop.fsm.state)
    loop.policy.on_view(view)
    loop.run(DT)
    return loop


def _hidden(planner: MotionPlanner, view: HandView, q: np.ndarray) -> int:
    mask = view.mask(BASE.motion.clear_view.grow)
    return least_occluding([q], mask, view.intr, view.camera_in_base, planner.robot, ARM)[1]


def test_after_reaching_the_arm_waits_where_the_camera_sees_the_hand(planner):
    target, view = _view("C")
    loop = _loop(planner, view)
    loop.target(target)
    n = len(loop.commands)
    loop.run(12.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in loop.events and loop.fsm.state is State.TRACKING
    at_target = loop.sim.state(loop.now)[0]
    loop.run(6.0)
    assert len(loop.commands) == n + 1, "no move to a clear view after target_reached"
    waiting = loop.sim.state(loop.now)[0]
    planner.robot.set_keepout(target[:3, 3])  # the way there keeps out of the hand
    assert not any(planner.robot.touches(q) for q in loop.commands[-1].positions)
    assert _hidden(planner, view, at_target) - _hidden(planner, view, waiting) >= BASE.motion.clear_view.min_gain
    for _ in range(5):  # the hand stays: its targets do not pull the arm back over it
        loop.target(target)
        loop.run(0.2)
    assert len(loop.commands) == n + 1 and loop.events.count(Event.MOTION_STARTED) == 1
    moved = target.copy()
    moved[1, 3] += 2 * BASE.motion.target_reached  # under reactive_thr: as soon as from over the hand
    loop.target(moved)  # the hand moved on: the arm follows
    assert loop.events[-1] == Event.MOTION_STARTED and len(loop.commands) == n + 2


def test_the_way_to_a_clear_view_is_planned_once_however_long_the_scoring_takes(planner, monkeypatch):
    """Scoring the standoffs is not planning: the move is timed from when the scoring is over, so
    a slow scoring neither makes its plan late (planned again) nor lengthens the next commands' lead."""
    scored, planned = [0.0], []  # the time the scoring took so far on the policy's clock [s]; the plans

    def slow(*args):
        scored[0] += 0.1
        return least_occluding(*args)

    def counted(*args, **kwargs):
        planned.append(args)
        return to_joints(*args, **kwargs)

    to_joints = planner.to_joints
    monkeypatch.setattr(clear_view_module, "least_occluding", slow)
    monkeypatch.setattr(planner, "to_joints", counted)
    target, view = _view("C")
    loop = _loop(planner, view, clock=lambda: loop.now + scored[0])
    loop.target(target)
    loop.run(15.0, until=Event.TARGET_REACHED)
    assert loop.policy.clear_view.rested is not None and scored[0] > 0, "no move to a clear view"
    assert len(planned) == 1, "the way to the clear view was planned again"
    assert loop.policy.arm.switch(0.0) == pytest.approx(BASE.motion.timing.command_lead)


def test_the_way_to_a_clear_view_keeps_the_tool_speed_limit(planner):
    """The standoff is next to the hand: the separation monitor's limit holds on the way there
    as on every other plan near the hand."""
    target, view = _view("C")
    loop = _loop(planner, view)
    palm = target[:3, 3] - [0.0, 0.0, BASE.perception.target.lift + 0.02]
    loop.policy.on_person(
        hand_spheres(np.array(small_hand(palm, 0.02)), np.zeros(3), "panda_link0", 0.0, BASE.safety.person)
    )
    loop.target(target)
    loop.run(15.0, until=Event.TARGET_REACHED)
    assert loop.policy.clear_view.rested is not None, "no move to a clear view after target_reached"
    traj, arm = loop.commands[-1], ArmGeometry(planner.robot)
    fastest = max(arm.tool_speed(q, v) for q, v in zip(traj.positions, traj.velocities, strict=True))
    assert 0.0 < fastest <= BASE.safety.separation.reduced_speed * 1.02


def test_without_clear_view_the_arm_stays_over_the_hand(planner):
    target, view = _view("C")
    loop = Loop(planner, keep_reaching=True, values={"motion.clear_view.after_reach": False})
    loop.policy.on_view(view)
    loop.target(target)
    n = len(loop.commands)
    loop.run(15.0)
    assert Event.TARGET_REACHED in loop.events and len(loop.commands) == n


def _held_over_the_hand(planner: MotionPlanner, cfg: config.Config) -> tuple[Watched, int, np.ndarray, HandView]:
    """The camera goes quiet as the arm closes in over the hand at C (grasp mode): run past the
    watchdog's brake; the Watched loop and the hand's target and view."""
    from test_faults_watchdog import Watched

    target, view = _view("C")
    w = Watched(planner)
    w.loop.policy = make_policy(cfg, planner)
    w.loop.policy.on_state(w.loop.fsm.state)
    w.loop.policy.on_view(view)
    w.run(0.1)
    w.loop.target(target)
    while np.linalg.norm(w.loop.tcp_track[-1] - target[:3, 3]) > 0.2:  # cut while closing in
        w.run(DT)
    w.frames = False
    n = len(w.loop.commands)
    w.run(BASE.watchdog.frame_timeout + 4.0)
    assert Event.PERCEPTION_STALE in w.loop.events
    return w, n, target, view


def test_a_hold_over_the_hand_moves_to_a_clear_view_and_resumes(planner):
    """By default (grasp mode: no clear view after reaching): the watchdog brakes, then the arm
    backs off to where it would not hide the hand; with frames back it goes on to the target."""
    assert BASE.motion.clear_view.when_held
    w, n, target, view = _held_over_the_hand(planner, BASE)
    assert len(w.loop.commands) == n + 2, "a brake, then the move to a clear view"
    held = w.loop.sim.state(w.loop.now)[0]
    assert _hidden(planner, view, held) < BASE.motion.clear_view.min_gain
    w.frames = True
    w.seen = len(w.loop.events)
    w.run(10.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in w.loop.events[w.seen :]
    assert w.checker.violations == [], w.checker.violations


def test_without_when_held_a_hold_stays_where_it_braked(planner):
    cfg = config.with_values(BASE, {"motion.clear_view.when_held": False})
    w, n, _, view = _held_over_the_hand(planner, cfg)
    assert len(w.loop.commands) == n + 1, "the brake only"
    held = w.loop.sim.state(w.loop.now)[0]
    assert _hidden(planner, view, held) >= BASE.motion.clear_view.min_gain, "the arm still hides the hand"
