"""The metrics, the summary and the run plot on hand-made records (no ROS)."""

from __future__ import annotations

import pytest
from evaluation_records import A, D, above, command, meta, record, small_hand

from handover import config
from handover.evaluation.metrics import evaluate, planning_times, visits
from handover.evaluation.plots import plot_run
from handover.evaluation.record import RunRecord
from handover.evaluation.report import summarise

CFG = config.load()
EV = CFG.evaluation


def test_visits_are_the_marks_in_time_order():
    v = visits(record())
    assert [(x.index, x.mark) for x in v] == [(1, "A"), (2, "D")]
    assert v[0].start == 0.0 and v[0].end == pytest.approx(9.9) and v[1].start == pytest.approx(12.0)


def test_a_mark_visited_twice_is_two_visits_and_motion_before_the_first_is_no_visit():
    truth = [[0.0, None, False, *A], [0.1, "A", True, *A], [0.2, None, False, *A], [0.3, "A", True, *A]]
    rec = RunRecord(meta=meta(), truth=truth)
    assert [(x.index, x.mark, x.start) for x in visits(rec)] == [(1, "A", 0.1), (2, "A", 0.3)]


def test_reached_while_there_and_missed_when_late():
    tcp = [above(A, 5.0), above(D, 31.0)]  # at A in time; at D only after the bag ended
    m = evaluate(record(tcp=tcp), EV)
    assert [v.reached for v in m.visits] == [True, False]
    assert m.reached == 1


def test_reach_needs_the_tolerance_and_the_height_over_the_object():
    off = evaluate(record(tcp=[above(A, 5.0, dx=EV.reach_xy + 0.005)]), EV)
    assert off.reached == 0
    low = evaluate(record(tcp=[[5.0, A[0], A[1], A[2] - 0.01]]), EV)  # below the object centre
    assert low.reached == 0
    near = evaluate(record(tcp=[above(A, 5.0, dx=EV.reach_xy - 0.005)]), EV)
    assert near.reached == 1


def test_arriving_at_a_mark_after_the_hand_left_is_not_reaching_it():
    # the TCP is above A's spot at 15 s, when the hand is at D
    assert evaluate(record(tcp=[above(A, 15.0)]), EV).reached == 0


def test_observed_needs_a_trajectory_toward_the_object_while_the_hand_is_there():
    commands = [command(1.0, A), command(13.0, D)]
    m = evaluate(record(commands=commands), EV)
    assert [v.observed for v in m.visits] == [True, True]


def test_never_observed_when_no_trajectory_heads_there():
    commands = [command(1.0, A), command(13.0, (0.307, 0.0, 0.43))]  # second: home, not D
    m = evaluate(record(commands=commands), EV)
    assert [v.observed for v in m.visits] == [True, False]


def test_a_command_sent_on_the_way_counts_but_one_sent_before_the_hand_left_does_not():
    on_the_way = evaluate(record(commands=[command(1.0, A), command(11.0, D)]), EV)
    assert on_the_way.visits[1].observed
    # a (wrong) target near D sent while the hand was still at A is no reaction to the move
    early = evaluate(record(commands=[command(5.0, D)]), EV)
    assert not early.visits[1].observed


def test_a_stop_ends_the_heading():
    m = evaluate(record(commands=[command(11.0, D), command(11.5)]), EV)
    assert not m.visits[1].observed
    assert m.stops == 1


def test_reaction_latency_from_the_hand_leaving_to_the_first_trajectory():
    m = evaluate(record(commands=[command(1.0, A), command(9.95), command(11.2, D)]), EV)
    assert m.visits[0].reaction is None
    assert m.visits[1].reaction == pytest.approx(11.2 - 9.9)
    late = evaluate(record(commands=[command(1.0, A), command(31.0, D)]), EV)
    assert late.reactions == []


def test_no_reaction_once_the_fingers_hold_the_object():
    """Grasped before the arm answered the move: the arm takes the object home, and its next
    trajectory starts a new handover; a grasp of an earlier handover does not count."""
    commands = [command(1.0, A), command(9.0), command(11.2, D)]
    cases = {
        "grasped at the mark": ([[0.5, "hand_seen"], [9.0, "grasped"]], None),
        "grasped as the hand left": ([[0.5, "hand_seen"], [10.5, "grasped"]], None),
        "grasped after the answer": ([[0.5, "hand_seen"], [11.5, "grasped"]], 11.2 - 9.9),
        "an earlier handover's": ([[0.5, "hand_seen"], [0.8, "grasped"], [0.9, "hand_seen"]], 11.2 - 9.9),
    }
    for name, (events, reaction) in cases.items():
        m = evaluate(record(commands=commands, events=events, meta={"mode": "grasp"}), EV)
        assert m.visits[1].reaction == (None if reaction is None else pytest.approx(reaction)), name


def test_pose_computation_handover_and_total_times_come_from_the_events():
    events = [
        [0.5, "start"],
        [1.0, "hand_seen"],
        [2.0, "object_seen"],
        [2.25, "motion_started"],
        [9.0, "target_reached"],
        [9.5, "grasped"],
        [12.0, "end"],
        [12.1, "bogus"],
    ]
    m = evaluate(record(events=events, meta={"mode": "grasp"}), EV)
    assert m.pose_computation == pytest.approx([0.25])
    assert m.handover == pytest.approx([8.5])
    assert m.total == pytest.approx([11.0])
    assert [v.reached_event for v in m.visits] == [True, False]


def test_planning_time_pairs_a_target_with_the_next_trajectory_only():
    targets = [[1.0, 1.00, *A], [2.0, 2.00, *A], [3.0, 3.00, *D]]
    commands = [command(1.2, A), command(2.05), command(3.1, D), command(20.0, D)]
    # target 1 -> 0.2 s; target 2 is followed only by a stop, then target 3 comes first -> none; target 3 -> 0.1 s
    assert planning_times(record(targets=targets, commands=commands), EV.planning_window) == pytest.approx([0.2, 0.1])
    assert planning_times(record(targets=targets[2:], commands=[command(9.0, D)]), EV.planning_window) == []


def test_empty_record_gives_no_figures():
    m = evaluate(RunRecord(meta=meta()), EV)
    assert m.visits == [] and m.pose_computation == [] and m.planning == [] and m.total == []


def test_json_round_trip(tmp_path):
    rec = record(
        tcp=[above(A, 5.0)],
        events=[[1.0, "hand_seen"]],
        commands=[command(1.0, A)],
        timing=[{"t": 3.0, "figure": "total", "seconds": 2.0}],
        person=[[2.1, 2.0]],
    )
    path = tmp_path / "runs" / "r.json"
    rec.save(path)
    assert RunRecord.load(path) == rec and RunRecord.load(path).person[0].stamp == 2.0
    assert not list(path.parent.glob("*.part"))


def test_joints_and_the_3d_hand_survive_the_round_trip_and_older_rows_still_load(tmp_path):
    rec = record(joints=[[1.0, [0.1] * 7, [0.0] * 7], [1.04, [0.1] * 7, []]])
    rec.truth[0] = rec.truth[0]._replace(vx=0.5, keypoints=small_hand(A))
    path = tmp_path / "r.json"
    rec.save(path)
    back = RunRecord.load(path)
    assert back == rec and back.joints[1].dq == [] and back.truth[0].vx == 0.5
    assert back.truth[1].keypoints == [] and back.truth[1].vx == 0.0  # a row of the older six fields


def test_summary_and_plot(tmp_path):
    rec = record(
        tcp=[above(A, 5.0)],
        commands=[command(1.0, A), command(11.0, D)],
        states=[[0.0, "IDLE"], [0.5, "IDLE"], [1.0, "TRACKING"], [1.1, "MOVING"]],
    )
    text = summarise(rec, EV)
    assert "IDLE -> TRACKING -> MOVING" in text
    assert "observed 2/2, reached 1/2" in text
    assert "mark D" in text and "NOT reached" in text
    path = tmp_path / "run.png"
    plot_run(rec, path, CFG)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size < 200_000
