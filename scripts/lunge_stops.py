"""The lunge's protective stop per run, read from lunge (trajectory L) run records as
test/test_graph_lunge.py reads them: the first stop between the hand setting off
(``scene.lunge.dwell`` after the bag's start) and 1 s into the second visit, how long it held,
the nearest link to the true hand, contacts and handover outcomes. Prints one line per run,
then median and p95 of the stop's delay and length over the runs that stopped; the last line
is JSON. Run: python3 scripts/lunge_stops.py RUN_RECORD.json [...]
"""

from __future__ import annotations

import argparse
import json

from handover import config
from handover.evaluation.metrics import evaluate, median, p95
from handover.evaluation.record import RunRecord
from handover.evaluation.safety import SafetyJudge, stop_intervals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", nargs="+", help="run record JSON files of lunge bags (experiments --runs)")
    args = parser.parse_args()
    cfg = config.load()
    judge = SafetyJudge(cfg)
    delays, lengths, runs = [], [], []
    for path in args.records:
        record = RunRecord.load(path)
        m = evaluate(record, cfg.evaluation, judge)
        lunge = record.meta.bag_start + cfg.scene.lunge.dwell
        until = m.visits[1].visit.start + 1.0 if len(m.visits) > 1 else record.meta.bag_end
        during = [(a, b) for a, b in stop_intervals(record) if lunge <= a <= until]
        run = {
            "bag": record.meta.bag,
            "stop_after_lunge_start": during[0][0] - lunge if during else None,
            "stopped": during[0][1] - during[0][0] if during else None,
            "min_separation": None if m.safety is None else m.safety.min_separation,
            "contacts": None if m.safety is None else m.safety.contacts,
            "outcomes": [h.outcome.value for h in m.handovers],
        }
        if during:
            delays.append(run["stop_after_lunge_start"])
            lengths.append(run["stopped"])
        runs.append(run)
        print(json.dumps(run))
    summary = {
        "runs": len(runs),
        "stopped": len(delays),
        "stop_after_lunge_start": {"median": median(delays), "p95": p95(delays)},
        "stopped_for": {"median": median(lengths), "p95": p95(lengths)},
        "contacts": sum(r["contacts"] or 0 for r in runs),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
