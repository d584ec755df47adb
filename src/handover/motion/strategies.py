"""The motion strategies: what a new target or a retreat request does (thesis Algorithms 3, 8, 9
and 10-13), behind a registry.

A strategy decides only these two things and what happens when a retreat arrives home; the
policy (:mod:`handover.motion.policy`) does the rest, alike for all of them: the watchdogs, the
near_target / target_reached checks of Algorithms 4 and 12, the grasp sequence, the clear view.
Each strategy is built from its own config slice by :meth:`Strategy.from_config` and registered
with :func:`register_strategy` under the name ``motion.strategy`` selects it by; a new strategy
is one class and its registration.

- :class:`ReactiveStrategy` (Algorithms 3, 8, 9): a target arriving while TRACKING stops the arm
  and replans from where it is, moving or not, including on its way home after a retreat. Where
  Algorithm 9 stopped on one target message and planned on the next, the stop and the new plan
  go out as one trajectory, continuous in velocity. With ``yield_grasp`` the grasp yields to the
  hand too: a target farther than ``replan_thr`` from the one taken, in REACHING or MOVING_DOWN
  before the fingers hold the object, sends hand_moved, opens the hand and replans from where
  the arm is (the thesis finished the descent, closed on air and went home first).
- :class:`BaselineStrategy` (Algorithms 10-13): a target arriving while a motion is in progress
  sends the arm all the way home first, and only then plans to the latest target; while MOVING,
  a target further than ``replan_thr`` from the one being reached sends hand_moved. Algorithm 11
  compares consecutive messages, which a slow drift never trips; here the comparison is with
  the target the arm is moving to.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

import numpy as np

from handover.config import BaselineConfig, MotionConfig, ReactiveConfig
from handover.fsm import Event, State
from handover.motion.actions import Actions, Mode


class Policy(Protocol):
    """What a strategy reads and calls of the policy playing it."""

    state: State  # the FSM's, as last heard
    mode: Mode
    target: np.ndarray | None  # the pose the arm is moving to (4x4)

    @property
    def grasping(self) -> bool:
        """The grasp sequence is under way: targets and retreats wait."""

    def awaiting_moving(self) -> bool:
        """motion_started is out but no /state has arrived since."""

    def resting_at(self, target: np.ndarray) -> bool:
        """keep_reaching: the arm rests at ``target`` already."""

    def go_to(self, now: float, out: Actions, target: np.ndarray) -> bool:
        """Plan to ``target`` and send (Mode.TO_TARGET, motion_started); False when not sent."""

    def go_home(self, now: float, out: Actions) -> bool:
        """Plan home and send (Mode.TO_HOME; :meth:`Strategy.on_home` on arrival); False when not sent."""

    def yield_to(self, now: float, out: Actions, target: np.ndarray, lift: float = 0.0) -> bool:
        """Until the fingers hold the object: hand_moved, open the hand, go to ``target`` through
        the point ``lift`` [m] above the tool; False (nothing done) once they hold it."""


class Strategy:
    """What a strategy decides; the default does nothing. ``policy`` is the one calling."""

    @classmethod
    def from_config(cls, motion: MotionConfig) -> Strategy:
        """The strategy built from its own slice of ``motion``; the default has none."""
        return cls()

    def retune(self, motion: MotionConfig) -> None:
        """Take the thresholds of ``motion`` from now on, keeping what the strategy holds."""

    def on_target(self, policy: Policy, target: np.ndarray, now: float, out: Actions) -> None:
        """A target (4x4) arrived."""

    def on_move_away(self, policy: Policy, now: float, out: Actions) -> None:
        """moving_away_to_home arrived (not during the grasp sequence)."""

    def on_home(self, policy: Policy, now: float, out: Actions) -> None:
        """A retreat (Mode.TO_HOME) arrived home."""


STRATEGIES: dict[str, type[Strategy]] = {}

S = TypeVar("S", bound=type[Strategy])


def register_strategy(name: str) -> Callable[[S], S]:
    """Class decorator: ``motion.strategy: name`` selects the class."""

    def register(cls: S) -> S:
        if name in STRATEGIES:
            raise ValueError(f"motion strategy {name!r} is registered already ({STRATEGIES[name].__name__})")
        STRATEGIES[name] = cls
        return cls

    return register


def make_strategy(motion: MotionConfig) -> Strategy:
    """The strategy ``motion.strategy`` names, built from its config slice."""
    if motion.strategy not in STRATEGIES:
        raise ValueError(f"motion.strategy {motion.strategy!r} is not one of {sorted(STRATEGIES)}")
    return STRATEGIES[motion.strategy].from_config(motion)


def _apart(a: np.ndarray, b: np.ndarray) -> float:
    """Distance [m] between the positions of two 4x4 poses."""
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3]))


@register_strategy("reactive")
class ReactiveStrategy(Strategy):
    """The proposed strategy: replan from the current state (Algorithms 3, 8, 9)."""

    def __init__(self, cfg: ReactiveConfig):
        self.cfg = cfg

    @classmethod
    def from_config(cls, motion: MotionConfig) -> ReactiveStrategy:
        return cls(motion.reactive)

    def retune(self, motion: MotionConfig) -> None:
        self.cfg = motion.reactive

    def on_target(self, policy: Policy, target: np.ndarray, now: float, out: Actions) -> None:
        """Algorithms 3, 9: in TRACKING, go to the target from wherever the arm is; in REACHING
        and MOVING_DOWN, with ``yield_grasp``, a target that moved on gives the grasp up.

        While motion_started awaits its MOVING the pose planner may still send targets; it
        compares the hand with its own last one (Algorithm 2), not with the one the arm took, so
        one farther than ``replan_thr`` must be taken: ignored, the arm would finish where the
        hand had left."""
        if policy.state in (State.REACHING, State.MOVING_DOWN):
            if self.cfg.yield_grasp and _apart(target, policy.target) > self.cfg.replan_thr:
                policy.yield_to(now, out, target, self.cfg.yield_lift)
            return
        if policy.state is not State.TRACKING:
            return
        if policy.awaiting_moving() and _apart(target, policy.target) <= self.cfg.replan_thr:
            return
        if policy.grasping or policy.resting_at(target):
            return
        policy.go_to(now, out, target)

    def on_move_away(self, policy: Policy, now: float, out: Actions) -> None:
        """Algorithm 8: head home so the camera sees the hand; a target redirects it."""
        policy.go_home(now, out)


@register_strategy("baseline")
class BaselineStrategy(Strategy):
    """The baseline: home first, then the new target (Algorithms 10-13)."""

    def __init__(self, cfg: BaselineConfig):
        self.cfg = cfg
        self.pending: np.ndarray | None = None  # the target to plan to once home

    @classmethod
    def from_config(cls, motion: MotionConfig) -> BaselineStrategy:
        return cls(motion.baseline)

    def retune(self, motion: MotionConfig) -> None:
        self.cfg = motion.baseline

    def on_target(self, policy: Policy, target: np.ndarray, now: float, out: Actions) -> None:
        """Algorithms 10, 11: MOVING and moved on -> hand_moved; TRACKING with a motion in
        progress -> home first, the latest target remembered; standing -> to the target."""
        if policy.grasping:
            return
        if policy.state is State.MOVING and policy.mode in (Mode.TO_TARGET, Mode.HELD):
            if _apart(target, policy.target) > self.cfg.replan_thr:
                out.events.append(Event.HAND_MOVED)
            return
        if policy.state is not State.TRACKING or policy.awaiting_moving():
            return
        if policy.mode is Mode.TO_HOME:
            self.pending = target  # on the way home already: remember the latest target
        elif policy.mode in (Mode.TO_TARGET, Mode.HELD):
            self.pending = target
            policy.go_home(now, out)
        elif not policy.resting_at(target):
            policy.go_to(now, out, target)

    def on_move_away(self, policy: Policy, now: float, out: Actions) -> None:
        """Algorithm 13: head home; the arm must arrive there before any new target."""
        self.pending = None
        policy.go_home(now, out)

    def on_home(self, policy: Policy, now: float, out: Actions) -> None:
        """Algorithm 11's recursion: home, so on to the latest target."""
        if self.pending is not None and policy.state is State.TRACKING:
            target, self.pending = self.pending, None
            policy.go_to(now, out, target)
