"""Regression of the whole graph in keep-reaching mode with occlusion: on a rest10 bag
(15 s at the first mark, 10 s at the others) the reactive strategy reaches every mark; the
baseline's count is recorded beside it (in the test output and ``keep_reaching.json``).

Each run is ``python -m handover.ros.tools.run`` in a subprocess (test/graph_runs.py).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from graph_runs import record_run, scene_bag

from handover import config
from handover.evaluation.metrics import evaluate
from handover.evaluation.record import RunRecord

BAG = "N_ball_rest10_s1.bag"

pytestmark = pytest.mark.skipif(shutil.which("roslaunch") is None, reason="needs the workspace: source build/env.sh")


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    args = ("--trajectory", "N", "--object", "ball", "--profile", "rest10", "--seed", "1")
    return scene_bag(tmp_path_factory.mktemp("bags"), BAG, *args)


def _run(bag: Path, strategy: str, out: Path) -> RunRecord:
    variant = ("--strategy", strategy, "--occlusion", "--mode", "keep_reaching", "--profile", "fast")
    return record_run(bag, out, strategy, *variant)


def test_reactive_reaches_every_mark_under_occlusion(bag, tmp_path):
    cfg = config.load().evaluation
    results = {}
    for strategy in ("reactive", "baseline"):
        record = _run(bag, strategy, tmp_path)
        assert record.meta.ended == "bag_end", f"{strategy}: the run ended by {record.meta.ended}"
        m = evaluate(record, cfg)
        results[strategy] = {"reached": m.reached, "visits": len(m.visits), "stops": m.stops}
        assert [s for _, s in record.states].count("MOVING_DOWN") == 0, "keep_reaching must never grasp"
    print(f"keep_reaching on {BAG} with occlusion: {json.dumps(results)}")
    target = Path(os.environ.get("HANDOVER_RESULTS", tmp_path)) / "keep_reaching.json"
    target.write_text(json.dumps(results, indent=1))
    assert results["reactive"]["visits"] == 4
    assert results["reactive"]["reached"] == results["reactive"]["visits"], results
