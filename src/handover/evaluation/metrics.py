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
- **Time to handover**: ``hand_seen`` -> the cycle's first ``grasped`` (the motion node: the
  fingers have closed on the object), per grasp (HandoverTiming): what the person waits for,
  without the way home. Only in grasp mode; runs recorded before ``grasped`` existed have none.
- **Reaction latency**: CHOSEN: for visits 2-4, from the instant the hand starts to move away
  from the previous mark (the end of the previous visit, ground truth) to the first trajectory
  command after it; none when no trajectory is sent before the end of the visit, and none when
  the fingers closed on the object (``grasped``) after the handover under way began
  (``hand_seen``) and before that command: the handover was made, the arm takes the object
  home, and its next trajectory toward the hand starts the next handover, not a reaction.
- **Safety figures and handover outcomes**: per run and per visit, :mod:`handover.evaluation.safety`
  (minimum separation, peak tool speed in the zone, time in protective stop, hand contacts;
  outcomes in HandoverSim's categories); only for runs recorded with the joints on bags whose
  truth has the 3D hand.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import statistics

from handover.config import EvaluationConfig
from handover.evaluation import safety
from handover.evaluation.record import Command, RunRecord, TruthFrame
from handover.evaluation.safety import Handover, Outcome, SafetyFigures, SafetyJudge
from handover.evaluation.variant import Variant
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
    safety: SafetyFigures | None = None  # None: not measured


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    visits: list[VisitResult]
    pose_computation: list[float]
    planning: list[float]
    total: list[float]
    stops: int  # empty trajectories sent (stop the arm): replans, the baseline's stops and the watchdogs'
    handover: list[float] = dataclasses.field(default_factory=list)  # [s] hand_seen -> grasped, per grasp
    safety: SafetyFigures | None = None  # None: not measured (no joints or no 3D hand recorded)
    handovers: list[Handover] = dataclasses.field(default_factory=list)  # grasp mode, measured runs
    sensing: list[float] = dataclasses.field(default_factory=list)  # [s] each person geometry's age on arrival

    def outcomes(self, outcome: Outcome) -> int:
        return sum(h.outcome is outcome for h in self.handovers)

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


def median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def p95(values: list[float]) -> float | None:
    """The 95th percentile (inclusive method: within the values' range); the value itself for one."""
    if len(values) < 2:
        return values[0] if values else None
    return statistics.quantiles(values, n=20, method="inclusive")[-1]


@dataclasses.dataclass(frozen=True)
class BagResult:
    """One run of a cell: its bag's figures (times are means over the run's figures)."""

    bag: str  # "N-ball"
    reached: int  # visits reached (observed in grasp mode)
    visits: int
    missed_positions: list[int]  # 1-based visit indices not reached (not observed)
    reached_events: int
    stops: int
    pose_computation: float | None
    planning: float | None
    total: float | None
    reaction: float | None
    handover: float | None = None  # [s] time to handover
    # the safety figures (handover.evaluation.safety); None: not measured
    min_separation: float | None = None  # [m]
    peak_tool_speed: float | None = None  # [m/s] in the zone
    protective_stop: float | None = None  # [s]
    contacts: int | None = None
    success: int | None = None  # handovers per outcome (grasp mode)
    hand_contact: int | None = None
    timeout: int | None = None
    failed_grasp: int | None = None

    @classmethod
    def of(cls, bag: str, m: RunMetrics, grasp: bool) -> BagResult:
        """One run's row; ``grasp``: count visits observed, not reached."""
        f = m.safety
        counts = {o.value: m.outcomes(o) if f is not None and grasp else None for o in Outcome}
        return cls(
            bag=bag,
            reached=m.observed if grasp else m.reached,
            visits=len(m.visits),
            missed_positions=[v.visit.index for v in m.visits if not (v.observed if grasp else v.reached)],
            reached_events=m.reached_events,
            stops=m.stops,
            pose_computation=mean(m.pose_computation),
            planning=mean(m.planning),
            total=mean(m.total),
            reaction=mean(m.reactions),
            handover=mean(m.handover),
            min_separation=None if f is None else f.min_separation,
            peak_tool_speed=None if f is None else f.peak_tool_speed,
            protective_stop=None if f is None else f.protective_stop,
            contacts=None if f is None else f.contacts,
            **counts,
        )


def _extreme(values: list[float | None], pick) -> float | None:
    known = [v for v in values if v is not None]
    return pick(known) if known else None


def _total(values: list[float | None]) -> float | None:
    return _extreme(values, sum)


@dataclasses.dataclass(frozen=True)
class Cell:
    """One experiment with one variant over its bags: counts and timing means. ``reached`` counts
    visits observed in grasp mode (``counts == "observed"``), reached otherwise, of ``total``."""

    exp: str
    variant: Variant
    counts: str  # observed | reached
    reached: int
    total: int
    runs: int
    pose_computation: float | None  # [s] means over every figure of every run
    planning: float | None
    total_time: float | None
    reaction: float | None
    per_run: list[BagResult]
    handover_time: float | None = None  # [s] mean time to handover; None in cells made before it was measured
    # the safety figures over the measured runs (None: none measured): the smallest separation,
    # the highest tool speed in the zone, totals of the rest
    min_separation: float | None = None  # [m]
    peak_tool_speed: float | None = None  # [m/s]
    protective_stop: float | None = None  # [s]
    contacts: int | None = None
    success: int | None = None
    hand_contact: int | None = None
    timeout: int | None = None
    failed_grasp: int | None = None
    # the spread of the reaction latency and of the time to handover over every figure of every run
    reaction_median: float | None = None  # [s]
    reaction_p95: float | None = None  # [s]
    handover_median: float | None = None  # [s]
    # the age of the person's geometry when the motion side received it (T_r's sensing part)
    sensing_median: float | None = None  # [s]
    sensing_p95: float | None = None  # [s]

    @classmethod
    def from_dict(cls, data: dict) -> Cell:
        """The inverse of ``dataclasses.asdict`` (a cell of experiments.json)."""
        return cls(
            **{
                **data,
                "variant": Variant.from_dict(data["variant"]),
                "per_run": [BagResult(**r) for r in data["per_run"]],
            }
        )

    @classmethod
    def of(cls, exp: str, variant: Variant, runs: list[tuple[str, RunMetrics]], grasp: bool) -> Cell:
        """The cell of ``(bag, metrics)`` runs; ``grasp``: count visits observed, not reached."""
        per_run = [BagResult.of(bag, m, grasp) for bag, m in runs]
        metrics = [m for _, m in runs]
        reactions = [x for m in metrics for x in m.reactions]
        handovers = [x for m in metrics for x in m.handover]
        sensing = [x for m in metrics for x in m.sensing]
        return cls(
            exp=exp,
            variant=variant,
            counts="observed" if grasp else "reached",
            reached=sum(r.reached for r in per_run),
            total=sum(r.visits for r in per_run),
            runs=len(runs),
            pose_computation=mean([x for m in metrics for x in m.pose_computation]),
            planning=mean([x for m in metrics for x in m.planning]),
            total_time=mean([x for m in metrics for x in m.total]),
            reaction=mean(reactions),
            per_run=per_run,
            handover_time=mean(handovers),
            reaction_median=median(reactions),
            reaction_p95=p95(reactions),
            handover_median=median(handovers),
            sensing_median=median(sensing),
            sensing_p95=p95(sensing),
            min_separation=_extreme([r.min_separation for r in per_run], min),
            peak_tool_speed=_extreme([r.peak_tool_speed for r in per_run], max),
            **{k: _total([getattr(r, k) for r in per_run]) for k in ("protective_stop", "contacts", *Outcome)},
        )


def visits(record: RunRecord) -> list[Visit]:
    """The maximal runs of ground-truth frames with one mark, in time order."""
    out: list[Visit] = []
    current: Visit | None = None  # the visit under way
    for frame in record.truth:
        if current is not None and frame.mark == current.mark:
            current = dataclasses.replace(current, end=frame.t)
            continue
        if current is not None:
            out.append(current)
        current = None if frame.mark is None else Visit(len(out) + 1, frame.mark, frame.t, frame.t)
    if current is not None:
        out.append(current)
    return out


class _Truth:
    """The object centre at any bag time (nearest earlier frame)."""

    def __init__(self, record: RunRecord):
        self.frames = record.truth
        self.t = [frame.t for frame in record.truth]

    def at(self, t: float) -> TruthFrame:
        return self.frames[max(bisect.bisect_right(self.t, t) - 1, 0)]


def _horizontal(x: float, y: float, obj: TruthFrame) -> float:
    """[m] from (x, y) to the object centre, in the horizontal plane."""
    return math.hypot(x - obj.ox, y - obj.oy)


def _observed(record: RunRecord, visit: Visit, after: float, truth: _Truth, cfg: EvaluationConfig) -> bool:
    """Some instant of the visit at which the current command heads to the object (see module doc)."""
    active = None  # the command in force when the visit starts
    for command in record.commands:
        if command.t > visit.end:
            break
        if command.t <= visit.start:
            active = command
            continue
        if _heads_to(command, after, truth.at(command.t), cfg):
            return True
    return active is not None and _heads_to(active, after, truth.at(visit.start), cfg)


def _heads_to(command: Command, after: float, obj: TruthFrame, cfg: EvaluationConfig) -> bool:
    c = command
    return not c.is_stop and c.t > after and c.gx is not None and _horizontal(c.gx, c.gy, obj) <= cfg.observe_xy


def _reached(record: RunRecord, visit: Visit, truth: _Truth, cfg: EvaluationConfig) -> bool:
    for s in record.tcp:
        if visit.start <= s.t <= visit.end:
            obj = truth.at(s.t)
            if _horizontal(s.x, s.y, obj) <= cfg.reach_xy and 0.0 <= s.z - obj.oz <= cfg.reach_z_max:
                return True
    return False


def _reaction(record: RunRecord, visit: Visit, moved: float) -> float | None:
    command = next((c for c in record.commands if c.t > moved and not c.is_stop), None)
    if command is None or command.t > visit.end:
        return None
    began = max(
        (e.t for e in record.events if e.t <= moved and parse_event(e.name) is Event.HAND_SEEN), default=-math.inf
    )
    if any(began <= e.t <= command.t and parse_event(e.name) is Event.GRASPED for e in record.events):
        return None
    return command.t - moved


def planning_times(record: RunRecord, window: float) -> list[float]:
    """Target -> the next trajectory command, when it comes before the next target (wall clock)."""
    out = []
    walls = [c.wall for c in record.commands if not c.is_stop]
    targets = [target.wall for target in record.targets]
    for k, target in enumerate(targets):
        i = bisect.bisect_right(walls, target)
        if i == len(walls):
            break
        latency = walls[i] - target
        if latency <= window and (k + 1 == len(targets) or walls[i] < targets[k + 1]):
            out.append(latency)
    return out


def timing_figures(record: RunRecord) -> dict[str, list[float]]:
    """The timer node's figures from the recorded events, by name (pose_computation, handover,
    total), each a list in time order."""
    timing = HandoverTiming()
    figures: dict[str, list[float]] = {"pose_computation": [], "handover": [], "total": []}
    for stamped in record.events:
        event = parse_event(stamped.name)
        if event is None:
            continue
        figure = timing.on_event(event, stamped.t)
        if figure is not None:
            figures[figure["figure"]].append(figure["seconds"])
    return figures


def evaluate(record: RunRecord, cfg: EvaluationConfig, judge: SafetyJudge | None = None) -> RunMetrics:
    """The run's figures; with ``judge``, also its safety figures and handover outcomes where the
    record allows them."""
    samples = None if judge is None else judge.samples(record)
    stops = safety.stop_intervals(record)
    truth = _Truth(record)
    reached_at = [e.t for e in record.events if parse_event(e.name) is Event.TARGET_REACHED]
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
                safety=None if samples is None else safety.figures(samples, stops, visit.start, visit.end),
            )
        )
    figures = timing_figures(record)
    planning = planning_times(record, cfg.planning_window)
    return RunMetrics(
        results,
        figures["pose_computation"],
        planning,
        figures["total"],
        sum(1 for c in record.commands if c.is_stop),
        figures["handover"],
        safety=None if samples is None else safety.figures(samples, stops),
        handovers=safety.handovers(record, safety.contact_starts(samples), cfg.handover_timeout)
        if samples is not None and record.meta.variant.mode == "grasp"
        else [],
        sensing=[p.t - p.stamp for p in record.person],
    )
