"""The thesis's metrics (chapter 4; SPEC 9) computed from a RunRecord, with fixed definitions.

Where the thesis is vague, the choice made here is marked CHOSEN; the report repeats this text.

- **Visit** (one "pose" of the thesis): a maximal run of ground-truth frames with the same mark;
  it starts when the hand arrives at the mark (the scene's dwell begins) and ends when the hand
  starts to move away. A trajectory of four marks has four visits, numbered 1-4 in time order
  (the thesis's "positions 1 to 4").
- **Observed** (experiment 1: "the robot starts moving toward the pose before the hand moves on"):
  CHOSEN: at some instant of the visit, the controller's current command (the last one sent) is
  a trajectory, not a stop, sent after the previous visit ended, whose last TCP lies within
  ``evaluation.observe_xy`` horizontally of the ground-truth object at that instant. A command
  sent while the hand was still on its way counts when it already heads where the hand stops.
- **Reached** (experiments 2 and 3: "the arm reaches the pose while the hand is there"):
  CHOSEN: some TCP sample of the visit lies within ``evaluation.reach_xy`` horizontally of the
  ground-truth object centre and between 0 and ``evaluation.reach_z_max`` above it. This is
  measured against the truth, not against the system's own target, so a perception offset
  larger than the tolerance counts as a miss. ``reached_events`` also counts visits during which
  the motion node sent ``target_reached`` (its own, perception-based view).
- **Pose computation time**: ``object_seen`` -> the ``motion_started`` that follows it
  (thesis; the timer node's definition, :class:`handover.timer.HandoverTiming`, applied to the
  recorded events).
- **Planning time**: CHOSEN (the motion node does not publish its own figure): for each target on
  /pose_target_typed followed, before the next target and within
  ``evaluation.planning_window``, by a trajectory command, the wall time between the two as the
  recorder saw them (IK + OMPL + TOPP-RA + two message hops; MoveIt's figure in the thesis had
  no hops). Trajectories sent on events (the baseline's way home, the retreat) do not count.
- **Total time**: ``hand_seen`` -> ``end`` of one handover cycle (thesis; HandoverTiming); only in
  grasp mode, keep_reaching never ends a cycle.
- **Reaction latency**: CHOSEN: for visits 2-4, from the instant the hand starts to move away
  from the previous mark (the end of the previous visit, ground truth) to the first trajectory
  command after it; none when no trajectory is sent before the end of the visit.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import statistics

from handover.config import EvaluationConfig
from handover.evaluation.record import RunRecord
from handover.fsm import Event, parse_event
from handover.timer import HandoverTiming


@dataclasses.dataclass(frozen=True)
class Visit:
    """The hand at one mark: ground-truth interval [start, end] in bag time."""

    index: int  # 1-based, time order
    mark: str
    start: float
    end: float


@dataclasses.dataclass(frozen=True)
class VisitResult:
    visit: Visit
    observed: bool
    reached: bool
    reached_event: bool
    reaction: float | None  # [s] None for visit 1 or when nothing was sent in time


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    visits: list[VisitResult]
    pose_computation: list[float]
    planning: list[float]
    total: list[float]
    stops: int  # empty trajectories sent (stop the arm): replans, the baseline's stops and the watchdogs'

    @property
    def observed(self) -> int:
        return sum(v.observed for v in self.visits)

    @property
    def reached(self) -> int:
        return sum(v.reached for v in self.visits)

    @property
    def reached_events(self) -> int:
        return sum(v.reached_event for v in self.visits)

    @property
    def reactions(self) -> list[float]:
        return [v.reaction for v in self.visits if v.reaction is not None]


def mean(values: list[float]) -> float | None:
    return statistics.fmean(values) if values else None


def visits(record: RunRecord) -> list[Visit]:
    """The maximal runs of ground-truth frames with one mark, in time order."""
    out: list[Visit] = []
    current: tuple[str, float, float] | None = None
    for t, mark, *_ in record.truth:
        if current is not None and mark == current[0]:
            current = (current[0], current[1], t)
            continue
        if current is not None:
            out.append(Visit(len(out) + 1, *current))
        current = None if mark is None else (mark, t, t)
    if current is not None:
        out.append(Visit(len(out) + 1, *current))
    return out


class _Truth:
    """The object centre at any bag time (nearest earlier frame)."""

    def __init__(self, record: RunRecord):
        self.t = [row[0] for row in record.truth]
        self.xyz = [row[3:6] for row in record.truth]

    def at(self, t: float) -> list[float]:
        i = max(bisect.bisect_right(self.t, t) - 1, 0)
        return self.xyz[i]


def _horizontal(a: list[float], b: list[float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _observed(record: RunRecord, visit: Visit, after: float, truth: _Truth, cfg: EvaluationConfig) -> bool:
    """Some instant of the visit at which the current command heads to the object (see module doc)."""
    active = None  # the command in force when the visit starts
    for command in record.commands:
        t = command[0]
        if t > visit.end:
            break
        if t <= visit.start:
            active = command
            continue
        if _heads_to(command, after, truth.at(t), cfg):
            return True
    return active is not None and _heads_to(active, after, truth.at(visit.start), cfg)


def _heads_to(command: list, after: float, obj: list[float], cfg: EvaluationConfig) -> bool:
    t, _, points, _, gx, gy, _ = command
    return points > 0 and t > after and gx is not None and _horizontal([gx, gy], obj) <= cfg.observe_xy


def _reached(record: RunRecord, visit: Visit, truth: _Truth, cfg: EvaluationConfig) -> bool:
    for t, x, y, z in record.tcp:
        if visit.start <= t <= visit.end:
            obj = truth.at(t)
            if _horizontal([x, y], obj) <= cfg.reach_xy and 0.0 <= z - obj[2] <= cfg.reach_z_max:
                return True
    return False


def _reaction(record: RunRecord, visit: Visit, moved: float) -> float | None:
    for command in record.commands:
        if command[0] > moved and command[2] > 0:
            return command[0] - moved if command[0] <= visit.end else None
    return None


def planning_times(record: RunRecord, window: float) -> list[float]:
    """Target -> the next trajectory command, when it comes before the next target (wall clock)."""
    out = []
    commands = [c for c in record.commands if c[2] > 0]
    walls = [c[1] for c in commands]
    targets = [row[1] for row in record.targets]
    for k, target in enumerate(targets):
        i = bisect.bisect_right(walls, target)
        if i == len(walls):
            break
        latency = walls[i] - target
        if latency <= window and (k + 1 == len(targets) or walls[i] < targets[k + 1]):
            out.append(latency)
    return out


def timing_figures(record: RunRecord) -> tuple[list[float], list[float]]:
    """(pose computation times, total times) from the recorded events, as the timer node defines them."""
    timing = HandoverTiming()
    pose, total = [], []
    for t, name in record.events:
        event = parse_event(name)
        if event is None:
            continue
        figure = timing.on_event(event, t)
        if figure is None:
            continue
        (pose if figure["figure"] == "pose_computation" else total).append(figure["seconds"])
    return pose, total


def evaluate(record: RunRecord, cfg: EvaluationConfig) -> RunMetrics:
    truth = _Truth(record)
    reached_at = [t for t, name in record.events if parse_event(name) is Event.TARGET_REACHED]
    results = []
    marks = visits(record)
    for k, visit in enumerate(marks):
        after = marks[k - 1].end if k else -math.inf
        results.append(
            VisitResult(
                visit=visit,
                observed=_observed(record, visit, after, truth, cfg),
                reached=_reached(record, visit, truth, cfg),
                reached_event=any(visit.start <= t <= visit.end for t in reached_at),
                reaction=_reaction(record, visit, after) if k else None,
            )
        )
    pose, total = timing_figures(record)
    stops = sum(1 for c in record.commands if c[2] == 0)
    return RunMetrics(results, pose, planning_times(record, cfg.planning_window), total, stops)
