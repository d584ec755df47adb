"""Where the time to handover goes: hand_seen -> object_seen -> motion_started ->
target_reached -> grasped, per handover of grasp-mode run records.

A handover is counted from a ``hand_seen`` to the next ``grasped`` when each step's event
came in between (the first of each); one that ends (``end``, ``grasp_failed``) without
``grasped`` is left out. Prints median and p95 of each step and of the whole; the last line
is JSON. Run: python3 scripts/handover_budget.py RUN_RECORD.json [...]
"""

from __future__ import annotations

import argparse
import json

from handover.evaluation.metrics import median, p95
from handover.evaluation.record import RunRecord
from handover.fsm import Event, parse_event

STEPS = (Event.HAND_SEEN, Event.OBJECT_SEEN, Event.MOTION_STARTED, Event.TARGET_REACHED, Event.GRASPED)


def handovers(record: RunRecord) -> list[dict[Event, float]]:
    """The bag time of each step's event, per complete handover."""
    out, steps = [], None
    for stamped in record.events:
        event = parse_event(stamped.name)
        if event is Event.HAND_SEEN and steps is None:
            steps = {event: stamped.t}
        elif steps is not None and event in STEPS and event not in steps:
            steps[event] = stamped.t
            if event is Event.GRASPED:
                if len(steps) == len(STEPS):
                    out.append(steps)
                steps = None
        elif event in (Event.END, Event.GRASP_FAILED):
            steps = None
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="run record JSON files (experiments --runs)")
    args = parser.parse_args()
    rows = [h for path in args.records for h in handovers(RunRecord.load(path))]
    summary = {}
    for a, b in [*zip(STEPS, STEPS[1:], strict=False), (STEPS[0], STEPS[-1])]:
        values = [h[b] - h[a] for h in rows]
        name = f"{a} -> {b}"
        summary[name] = {"median": median(values), "p95": p95(values), "n": len(values)}
        if values:
            print(f"{name}: median {summary[name]['median']:.3f} s, p95 {summary[name]['p95']:.3f} s (n={len(values)})")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
