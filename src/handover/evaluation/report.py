"""Text out of runs: the one-run summary (``make demo``) and the experiments' Markdown report."""

from __future__ import annotations

import statistics

from handover.config import EvaluationConfig
from handover.evaluation.metrics import RunMetrics, evaluate, mean
from handover.evaluation.record import RunRecord


def _seconds(values: list[float]) -> str:
    if not values:
        return "none"
    if len(values) == 1:
        return f"{values[0]:.3f} s"
    p95 = statistics.quantiles(values, n=20, method="inclusive")[-1]
    return f"mean {mean(values):.3f} s, median {statistics.median(values):.3f} s, p95 {p95:.3f} s (n={len(values)})"


def _visit_lines(metrics: RunMetrics, t0: float) -> list[str]:
    """One line per visit, times from the bag's start."""
    lines = []
    for v in metrics.visits:
        reaction = "" if v.reaction is None else f", reaction {v.reaction:.2f} s"
        lines.append(
            f"  {v.visit.index}. mark {v.visit.mark} {v.visit.start - t0:.1f}-{v.visit.end - t0:.1f} s: "
            f"{'observed' if v.observed else 'NOT observed'}, {'reached' if v.reached else 'NOT reached'}"
            f"{' (target_reached sent)' if v.reached_event else ''}{reaction}"
        )
    return lines


def summarise(record: RunRecord, cfg: EvaluationConfig) -> str:
    """What the run did, for a person: states visited, poses observed/reached, the timing figures."""
    m = record.meta
    metrics = evaluate(record, cfg)
    states: list[str] = []
    for _, name in record.states:
        if not states or states[-1] != name:
            states.append(name)
    n = len(metrics.visits)
    lines = [
        f"run: {m.bag} ({m.trajectory}-{m.obj}, {m.scene}), strategy {m.strategy}, "
        f"occlusion {'on' if m.occlusion else 'off'}, mode {m.mode}, profile {m.profile}, rate {m.rate}",
        f"  played {m.bag_end - m.bag_start:.1f} s of bag in {m.wall_seconds:.1f} s ({m.ended}, load {m.load:.2f})",
        "  states: " + (" -> ".join(states) if states else "none"),
        f"  poses observed {metrics.observed}/{n}, reached {metrics.reached}/{n} "
        f"(target_reached sent during {metrics.reached_events}/{n})",
        *_visit_lines(metrics, m.bag_start),
        f"  pose computation (object_seen -> motion_started): {_seconds(metrics.pose_computation)}",
        f"  planning (target -> trajectory): {_seconds(metrics.planning)}",
        f"  total (hand_seen -> end): {_seconds(metrics.total)}",
        f"  reaction latency (hand starts to move -> new trajectory): {_seconds(metrics.reactions)}",
        f"  recorded: {len(record.events)} events, {len(record.commands)} commands, "
        f"{len(record.targets)} targets, {len(record.tcp)} TCP samples, {len(record.truth)} truth frames",
    ]
    return "\n".join(lines)
