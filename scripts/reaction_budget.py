"""Where the reaction latency goes: the hand's own share, perception's and motion's, per visit.

The experiments' reaction latency (handover.evaluation.metrics: the hand starts to move away
from a mark -> the first trajectory command after it) is split at two instants of each run
record:
- threshold: the true object is ``perception.target.reactive_thr`` from where it rested
  (Algorithm 2 publishes no new target before the box has moved this far, so no perception of
  the thesis's design reacts sooner; the hand's minimum-jerk start sets this share);
- target: the first target the recorder heard farther than ``reactive_thr`` from the last one
  before the move (perception: frames, the image nodes, pose_planner, two hops);
- command: the reaction's command (motion: planning, the command lead, one hop). A command that
  comes before that target answers an earlier one (a target still within the threshold).
Visits without a reaction (none sent before the visit ended) are left out, as in the report.
Prints one row per visit, then median and p95 of each share; the last line is JSON.
Run: python3 scripts/reaction_budget.py RUN_RECORD.json [...]
"""

from __future__ import annotations

import argparse
import json
import math

from handover import config
from handover.evaluation.metrics import median, p95, visits
from handover.evaluation.record import RunRecord

SHARES = ("threshold", "perception", "motion", "reaction")


def _apart(frame, rest) -> float:
    return math.dist((frame.ox, frame.oy, frame.oz), (rest.ox, rest.oy, rest.oz))


def budget(record: RunRecord, thr: float) -> list[dict[str, float]]:
    """One row per visit 2..n that has a reaction: its shares [s]."""
    rows = []
    marks = visits(record)
    for before, visit in zip(marks, marks[1:], strict=False):
        moved = before.end
        command = next((c for c in record.commands if c.t > moved and not c.is_stop), None)
        if command is None or command.t > visit.end:
            continue
        rest = next(f for f in reversed(record.truth) if f.t <= moved)
        crossed = next((f.t for f in record.truth if f.t > moved and _apart(f, rest) > thr), math.nan)
        last = next((t for t in reversed(record.targets) if t.t <= moved), None)
        target = next(
            (
                t.t
                for t in record.targets
                if t.t > moved and (last is None or math.dist((t.x, t.y, t.z), (last.x, last.y, last.z)) > thr)
            ),
            math.nan,
        )
        rows.append(
            {
                "threshold": crossed - moved,
                "perception": target - crossed,
                "motion": command.t - target,
                "reaction": command.t - moved,
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="run record JSON files (experiments --runs)")
    args = parser.parse_args()
    thr = config.load().perception.target.reactive_thr
    rows = []
    for path in args.records:
        for row in budget(RunRecord.load(path), thr):
            rows.append(row)
            print(path.rsplit("/", 1)[-1], " ".join(f"{k} {row[k]:.3f}" for k in SHARES))
    summary = {}
    for k in SHARES:
        values = [row[k] for row in rows if not math.isnan(row[k])]
        summary[k] = {"median": median(values), "p95": p95(values), "n": len(values)}
        if values:
            print(f"{k}: median {summary[k]['median']:.3f} s, p95 {summary[k]['p95']:.3f} s (n={len(values)})")
    print(json.dumps({"reactive_thr": thr, **summary}))


if __name__ == "__main__":
    main()
