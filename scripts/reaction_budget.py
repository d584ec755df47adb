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
Visits without a reaction (by the report's definition) are left out.
Prints one row per visit, then median and p95 of each share; the last line is JSON.
Run: python3 scripts/reaction_budget.py RUN_RECORD.json [...]
"""

from __future__ import annotations

import argparse
import json
import math

from handover import config
from handover.config import Config
from handover.evaluation.metrics import evaluate, median, p95
from handover.evaluation.record import RunRecord

SHARES = ("threshold", "perception", "motion", "reaction")


def _apart(frame, rest) -> float:
    return math.dist((frame.ox, frame.oy, frame.oz), (rest.ox, rest.oy, rest.oz))


def budget(record: RunRecord, cfg: Config) -> list[dict[str, float]]:
    """One row per visit 2..n that has a reaction: its shares [s]."""
    thr = cfg.perception.target.reactive_thr
    rows = []
    results = evaluate(record, cfg.evaluation).visits
    for before, result in zip(results, results[1:], strict=False):
        if result.reaction is None:
            continue
        moved = before.visit.end
        answered = moved + result.reaction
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
                "motion": answered - target,
                "reaction": result.reaction,
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="run record JSON files (experiments --runs)")
    args = parser.parse_args()
    cfg = config.load()
    rows = []
    for path in args.records:
        for row in budget(RunRecord.load(path), cfg):
            rows.append(row)
            print(path.rsplit("/", 1)[-1], " ".join(f"{k} {row[k]:.3f}" for k in SHARES))
    summary = {}
    for k in SHARES:
        values = [row[k] for row in rows if not math.isnan(row[k])]
        summary[k] = {"median": median(values), "p95": p95(values), "n": len(values)}
        if values:
            print(f"{k}: median {summary[k]['median']:.3f} s, p95 {summary[k]['p95']:.3f} s (n={len(values)})")
    print(json.dumps({"reactive_thr": cfg.perception.target.reactive_thr, **summary}))


if __name__ == "__main__":
    main()
