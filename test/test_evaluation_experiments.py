"""The experiments runner's plan, cells and report on hand-made records (no ROS, no bags)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from evaluation_records import A, D, above, command, record, small_hand, truth, with_hand

from handover import config
from handover.evaluation.experiments import cells, main, plan
from handover.evaluation.metrics import median, p95
from handover.evaluation.record import PersonArrival
from handover.evaluation.report import write_report

CFG = config.load()


def test_plan_covers_every_combination_once():
    runs = plan(CFG, ["exp1", "exp2", "exp3"], "both", "both", "thesis", 1.0)
    assert len(runs) == 3 * 9 * 2 * 2  # experiments x bags x occlusion x strategy
    assert len({r.name for r in runs}) == len(runs)
    exp2 = [r for r in runs if r.exp == "exp2"]
    assert {r.scene for r in exp2} == {"rest15"} and {r.variant.mode for r in exp2} == {"keep_reaching"}
    assert {r.variant.mode for r in runs if r.exp == "exp1"} == {"grasp"}
    assert {r.scene for r in runs if r.exp == "exp3"} == {"rest10"}
    # the clear view after reaching as reactive.launch has it: the reactive strategy's only
    assert {(r.variant.strategy, r.variant.clear_view) for r in runs} == {("reactive", True), ("baseline", False)}


def test_sweep_is_the_reactive_strategy_at_each_threshold_without_occlusion():
    runs = plan(CFG, ["sweep"], "both", "both", "thesis", 1.0)
    assert len(runs) == 9 * len(CFG.evaluation.thresholds)
    assert {r.variant.strategy for r in runs} == {"reactive"} and {r.variant.occlusion for r in runs} == {False}
    assert sorted({r.variant.reactive_thr for r in runs}) == sorted(CFG.evaluation.thresholds)


def _records():
    """N-ball in exp2: the reactive run reaches both visits, the baseline only the first."""
    specs = plan(CFG, ["exp2"], "no", "both", "thesis", 1.0, ("N",), ("ball",))
    reactive = record(tcp=[above(A, 5.0), above(D, 20.0)], commands=[command(1.0, A), command(11.0, D)])
    baseline = record(tcp=[above(A, 5.0)], commands=[command(1.0, A)], meta={"strategy": "baseline"})
    return list(zip(specs, (reactive, baseline), strict=True))


def test_cells_count_reached_poses_per_strategy():
    table = cells(CFG, _records())
    by = {c.variant.strategy: c for c in table}
    assert (by["reactive"].reached, by["reactive"].total) == (2, 2)
    assert (by["baseline"].reached, by["baseline"].total) == (1, 2)
    assert by["baseline"].per_run[0].missed_positions == [2]
    assert all(c.exp == "exp2" and c.variant.occlusion is False and c.variant.predict is False for c in table)
    json.dumps({"cells": [dataclasses.asdict(c) for c in table]})  # the form of experiments.json


def test_report_puts_ours_beside_the_thesis(tmp_path):
    table = cells(CFG, _records())
    path = tmp_path / "experiments.md"
    write_report(path, table, _records(), CFG, "--exp 2")
    text = path.read_text()
    assert "| exp2 | no | 2/2 | 1/2 | 36/36 (4/4 on these bags) | 21/36 (2/4) |" in text
    assert "thesis table 4.11" in text
    assert "| N | ball | 0 | 1 | 0 | 2 |" in text  # missed: ours proposed, baseline; thesis proposed, baseline
    assert "Reached** (experiments 2 and 3" in text  # the definitions are repeated


def test_cells_and_report_give_the_reaction_spread_beside_its_mean(tmp_path):
    """The reaction target is a median and a p95 per cell: one figure is all three; the report's
    spread table has a row per cell."""
    table = cells(CFG, _records())
    reactive = next(c for c in table if c.variant.strategy == "reactive")
    assert reactive.reaction_median == reactive.reaction_p95 == reactive.reaction == pytest.approx(1.1)
    path = tmp_path / "experiments.md"
    write_report(path, table, _records(), CFG, "--exp 2")
    assert "| exp2 | no | proposed | 1.100 | 1.100 | - | - | - |" in path.read_text()


def test_cells_and_report_give_how_old_the_person_was_when_the_motion_side_saw_it(tmp_path):
    """The sensing part of T_r: each /person_geometry's arrival minus its frame's stamp."""
    records = _records()
    records[0][1].person = [
        PersonArrival(t=2.0 + 0.1 * k + age, stamp=2.0 + 0.1 * k) for k, age in enumerate([0.1, 0.1, 0.3])
    ]
    table = cells(CFG, records)
    reactive = next(c for c in table if c.variant.strategy == "reactive")
    assert reactive.sensing_median == pytest.approx(0.1) and reactive.sensing_p95 == pytest.approx(0.28)
    path = tmp_path / "experiments.md"
    write_report(path, table, records, CFG, "--exp 2")
    assert "| exp2 | no | proposed | 1.100 | 1.100 | - | 0.100 | 0.280 |" in path.read_text()


def test_the_p95_lies_between_the_median_and_the_largest():
    values = [0.1, 0.2, 0.3, 0.4, 1.0]
    assert median(values) == 0.3 and p95(values) == pytest.approx(0.88) and p95([0.2]) == 0.2 and p95([]) is None


def test_report_only_without_records_says_so(tmp_path, capsys):
    code = main(["--exp", "2", "--report-only", "--runs", str(tmp_path), "--out", str(tmp_path / "out")])
    assert code == 1 and "no run recorded" in capsys.readouterr().out


def test_sweep_report_has_one_column_per_threshold_beside_tables_3_1_to_3_3(tmp_path):
    specs = [s for s in plan(CFG, ["sweep"], "no", "reactive", "thesis", 1.0, ("N",), ("ball",))]
    events = [[1.0, "hand_seen"], [2.0, "object_seen"], [2.5, "motion_started"], [20.0, "end"]]
    records = [(s, record(events=events, meta={"mode": "grasp", "scene": "fluid"})) for s in specs]
    table = cells(CFG, records)
    assert [c.variant.reactive_thr for c in table] == sorted(CFG.evaluation.thresholds)
    assert {c.total_time for c in table} == {19.0}
    path = tmp_path / "experiments.md"
    write_report(path, table, records, CFG, "--exp sweep")
    text = path.read_text()
    assert "tables 3.1-3.3" in text and "| 1.5 cm | 3 cm | 5 cm | 7 cm |" in text
    assert "| N | ball | 0.500 | 0.500 | 0.500 | 0.500 | 0.063 | 0.051 | 0.096 | 0.032 |" in text  # ours, table 3.1
    assert "## Poses reached" not in text, "an empty goal table for a sweep alone"


def test_prediction_is_a_variant_of_the_reactive_strategy_only():
    runs = plan(CFG, ["exp2"], "yes", "both", "thesis", 1.0, ("N",), ("ball",), predict="both")
    variants = sorted((r.variant.strategy, r.variant.predict) for r in runs)
    assert variants == [("baseline", False), ("reactive", False), ("reactive", True)]
    assert len({r.name for r in runs}) == 3
    assert plan(CFG, ["exp2"], "no", "reactive", "thesis", 1.0, ("N",), ("ball",))[0].variant.predict is False


def test_report_shows_prediction_beside_proposed_and_baseline(tmp_path):
    specs = plan(CFG, ["exp2"], "no", "both", "thesis", 1.0, ("N",), ("ball",), predict="both")
    made = {
        ("reactive", False): record(tcp=[above(A, 5.0)], commands=[command(1.0, A)], meta={"clear_view": True}),
        ("reactive", True): record(
            tcp=[above(A, 5.0), above(D, 20.0)],
            commands=[command(1.0, A), command(11.0, D)],
            meta={"predict": True, "clear_view": True},
        ),
        ("baseline", False): record(tcp=[], commands=[], meta={"strategy": "baseline"}),
    }
    records = [(s, made[s.variant.strategy, s.variant.predict]) for s in specs]
    table = cells(CFG, records)
    assert [(c.variant.strategy, c.variant.predict, c.reached) for c in table] == [
        ("reactive", False, 1),
        ("reactive", True, 2),
        ("baseline", False, 0),
    ]
    path = tmp_path / "experiments.md"
    write_report(path, table, records, CFG, "--exp 2 --predict both")
    text = path.read_text()
    assert "| proposed (ours) | proposed + prediction (ours) | baseline (ours) |" in text
    assert "| exp2 | no | 1/2 | 2/2 | 0/2 |" in text
    assert "| N | ball | 1 | 0 | 2 | 0 | 2 |" in text  # missed: proposed, + prediction, baseline; thesis
    assert "P = proposed + prediction" in text
    assert "the clear view after reaching (keep_reaching) in the 'proposed', 'proposed + prediction' columns" in text


def test_rest5_is_experiment_4_and_reported_without_a_thesis_figure(tmp_path):
    specs = plan(CFG, ["exp4"], "yes", "reactive", "thesis", 1.0, ("N",), ("ball",), predict="yes")
    assert [(s.scene, s.variant.mode, s.variant.occlusion, s.variant.predict) for s in specs] == [
        ("rest5", "keep_reaching", True, True)
    ]
    records = [(specs[0], record(tcp=[above(A, 5.0)], commands=[command(1.0, A)], meta={"predict": True}))]
    table = cells(CFG, records)
    path = tmp_path / "experiments.md"
    write_report(path, table, records, CFG, "--exp 4 --occlusion yes --predict yes")
    text = path.read_text()
    assert "| exp4 | yes | 1/2 | - (not in the thesis) | - |" in text
    assert "### exp4, with occlusion" in text


def test_report_gives_the_time_to_handover_beside_the_total_and_a_dash_without_it(tmp_path):
    specs = plan(CFG, ["exp1"], "no", "both", "thesis", 1.0, ("N",), ("ball",))
    grasped = [[1.0, "hand_seen"], [2.0, "object_seen"], [2.5, "motion_started"], [4.0, "grasped"], [9.0, "end"]]
    before = [e for e in grasped if e[1] != "grasped"]  # recorded before the motion node told grasped
    runs = [record(events=grasped, meta={"mode": "grasp"}), record(events=before, meta={"strategy": "baseline"})]
    records = list(zip(specs, runs, strict=True))
    table = cells(CFG, records)
    by = {c.variant.strategy: c for c in table}
    assert (by["reactive"].handover_time, by["reactive"].total_time) == (3.0, 8.0)
    assert (by["baseline"].handover_time, by["baseline"].total_time) == (None, 8.0)
    path = tmp_path / "experiments.md"
    write_report(path, table, records, CFG, "--exp 1")
    text = path.read_text()
    assert "| 8.000 / 8.000 | 3.000 / - | " in text  # total, to handover: proposed / baseline
    assert "| N | ball | 3.000 | - | - | - |" in text  # the per-bag table: ours proposed, baseline; no thesis figure


def test_report_gives_the_safety_figures_beside_the_poses_reached_and_a_dash_unmeasured(tmp_path):
    specs = plan(CFG, ["exp1"], "no", "both", "thesis", 1.0, ("L",), ("ball",))
    assert [s.bag(tmp_path, 1).name for s in specs] == ["L_ball_fluid_s1.bag"] * 2  # the lunge, made like the rest
    hand = with_hand(truth(), lambda t: small_hand((0.9, 0.4, 0.1)))
    events = [[1.0, "hand_seen"], [6.0, "end"], [7.0, "protective_stop"], [8.5, "protective_resume"]]
    joints = [[t, list(CFG.motion.home), [0.0] * 7] for t in (1.0, 2.0)]
    reactive = record(events=events, joints=joints, truth=hand, meta={"mode": "grasp"})
    baseline = record(events=events, meta={"mode": "grasp", "strategy": "baseline"})  # recorded without the joints
    runs = list(zip(specs, (reactive, baseline), strict=True))
    table = cells(CFG, runs)
    by = {c.variant.strategy: c for c in table}
    assert by["reactive"].protective_stop == 1.5 and by["reactive"].contacts == 0 and by["reactive"].success == 1
    assert by["baseline"].min_separation is None and by["baseline"].success is None
    path = tmp_path / "experiments.md"
    write_report(path, table, runs, CFG, "--exp 1 --trajectories L")
    text = path.read_text()
    sep = f"{by['reactive'].min_separation:.3f}"
    assert "| exp1 | no | 0/2 | 0/2 | - (not in the thesis) | - |" in text
    # at rest within S_p of the hand (at the default human speed): in the zone at 0 m/s
    assert f"| exp1 | no | proposed | 0/2 | {sep} | 0.000 | 1.5 | 0 | 1 / 0 / 0 / 0 |" in text
    assert "| exp1 | no | baseline | 0/2 | - | - | - | - | - |" in text
    assert f"| L | ball | proposed | {sep} | 0.000 | 1.5 | 0 | 1 / 0 / 0 / 0 |" in text
    assert "HandoverSim" in text  # the definitions are repeated
