"""The hand/object state estimator and pose_planner's ``predict`` option: smoothing,
gap bridging, lead prediction, outlier gating, and the planner's events and targets with it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handover.config import load, with_values
from handover.fsm import Event, State
from handover.perception.estimator import HandEstimator, Update
from handover.perception.target import PosePlanner

CFG = load().perception
DESK = load().motion.collision.desk_top
EST = CFG.estimator
RATE = 30.0  # [Hz] the camera's
NOISE = EST.measurement_noise
SIZE = np.array([0.074, 0.025, 0.015])
HOME = np.array([0.5, 0.0, 0.2])


def _box(centre) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = centre
    return pose


def _static(estimator: HandEstimator, seconds: float, rng, start: float = 0.0) -> list[np.ndarray]:
    raw = []
    for i in range(int(seconds * RATE)):
        z = HOME + rng.normal(0.0, NOISE, 3)
        estimator.update(z, start + i / RATE)
        raw.append(z)
    return raw


def _predicting() -> PosePlanner:
    return PosePlanner.from_config(with_values(CFG, {"estimator.predict": True}), DESK)


def test_predict_is_off_by_default_so_the_thesis_behaviour_is_unchanged():
    assert not EST.predict and PosePlanner.from_config(CFG, DESK).estimator is None
    assert _predicting().estimator is not None


def test_noisy_static_boxes_converge_and_spread_less_than_the_raw_boxes():
    rng = np.random.default_rng(1)
    est = HandEstimator(EST)
    _static(est, 1.0, rng)
    raw, filtered = [], []
    for i in range(90):
        t = 1.0 + i / RATE
        z = HOME + rng.normal(0.0, NOISE, 3)
        est.update(z, t)
        raw.append(z)
        filtered.append(est.predict(t).position)
    raw_spread = np.linalg.norm(np.std(raw, axis=0))
    spread = np.linalg.norm(np.std(filtered, axis=0))
    assert spread < 0.75 * raw_spread
    assert np.linalg.norm(np.mean(filtered, axis=0) - HOME) < 0.002


def test_a_static_hand_hidden_half_a_second_stays_put_and_is_lost_beyond_the_horizon():
    rng = np.random.default_rng(2)
    est = HandEstimator(EST)
    _static(est, 2.0, rng)
    last = est.last_time
    bridged = est.predict(last + 0.5)
    assert bridged is not None and np.linalg.norm(bridged.position - HOME) < 0.004
    assert np.trace(bridged.covariance[:3, :3]) > np.trace(est.predict(last).covariance[:3, :3])
    assert est.lost(last + EST.gap_horizon + 0.01) and est.predict(last + EST.gap_horizon + 0.01) is None
    assert est.update(HOME + [0.3, 0.0, 0.0], last + EST.gap_horizon + 0.1) is Update.STARTED


CV = dataclasses.replace(EST, model="cv")


def test_a_hand_moving_at_035_m_s_is_predicted_within_2_cm_03_s_ahead():
    """model cv: constant velocity extrapolated."""
    rng = np.random.default_rng(3)
    est = HandEstimator(CV)
    velocity = np.array([0.35, 0.0, 0.0])
    lead, held = [], []
    for i in range(int(3.0 * RATE)):
        t = i / RATE
        est.update(HOME + velocity * t + rng.normal(0.0, NOISE, 3), t)
        if t >= 1.0:  # converged
            truth = HOME + velocity * (t + 0.3)
            lead.append(np.linalg.norm(est.predict(t, ahead=0.3).position - truth))
            held.append(np.linalg.norm(est.predict(t).position - truth))
    assert np.median(lead) < 0.02 and np.percentile(lead, 90) < 0.035
    assert np.median(held) > 0.09  # aiming at the last box would be 10 cm behind


def test_a_hidden_moving_hand_is_extrapolated_at_most_max_coast():
    est = HandEstimator(CV)
    velocity = np.array([0.0, 0.35, 0.0])
    for i in range(int(2.0 * RATE)):
        est.update(HOME + velocity * i / RATE, i / RATE)
    last, position = est.last_time, est.predict(est.last_time).position
    far = est.predict(last + 0.95).position
    assert np.linalg.norm(far - position) < 0.35 * EST.max_coast + 0.01


def test_one_bad_box_is_gated_and_a_real_jump_restarts_the_filter():
    rng = np.random.default_rng(4)
    est = HandEstimator(EST)
    _static(est, 1.0, rng)
    t = est.last_time
    before = est.predict(t).position
    assert est.update(HOME + [0.06, 0.0, 0.0], t + 1 / RATE) is Update.GATED
    assert np.linalg.norm(est.predict(t + 1 / RATE).position - before) < 0.002
    moved = HOME + [0.0, 0.15, 0.0]
    results = [est.update(moved, t + k / RATE) for k in range(2, 1 + EST.max_outliers)]
    assert results[-1] is Update.RESTARTED and Update.GATED in results[:-1]
    assert np.allclose(est.predict(est.last_time).position, moved)


def test_refusals_of_bad_input_and_old_boxes():
    est = HandEstimator(EST)
    with pytest.raises(ValueError):
        est.update(np.array([np.nan, 0.0, 0.0]), 0.0)
    with pytest.raises(ValueError):
        est.update(np.zeros(2), 0.0)
    with pytest.raises(ValueError):
        HandEstimator(dataclasses.replace(EST, measurement_noise=0.0))
    assert est.predict(0.0) is None and est.lost(0.0)
    assert est.update(HOME, 5.0) is Update.STARTED
    assert est.update(HOME, 4.9) is Update.STALE  # a late box
    assert est.update(HOME, 1.0) is Update.STARTED  # the clock went back (a replayed bag)


def _moving_targets(planner: PosePlanner, boxes) -> int:
    """Targets published in MOVING (each a replan of the arm) for a stream of boxes."""
    count = 0
    planner.on_box(State.TRACKING, _box(boxes[0]), SIZE, 0.9, 0.0)
    planner.state_changed()
    for i, centre in enumerate(boxes):
        events, target = planner.on_box(State.MOVING, _box(centre), SIZE, 0.9, i / RATE)
        if target is not None:
            count += 1
            assert events == [Event.HAND_MOVED] or count > 1
    return count


def test_predicting_planner_ignores_jitter_and_single_bad_boxes_that_replan_the_thesis_one():
    rng = np.random.default_rng(5)
    boxes = [HOME + rng.normal(0.0, NOISE, 3) for _ in range(int(4 * RATE))]
    for k in range(30, len(boxes), 30):  # a bad box every second (segmentation glitch)
        boxes[k] = HOME + [0.045, 0.0, 0.0]
    assert _moving_targets(PosePlanner.from_config(CFG, DESK), boxes) >= 3
    assert _moving_targets(_predicting(), boxes) == 0


def test_predicting_planner_bridges_a_gap_and_reports_lost_beyond_the_horizon():
    thesis, planner = PosePlanner.from_config(CFG, DESK), _predicting()
    for i in range(30):
        assert planner.on_box(State.TRACKING, _box(HOME), SIZE, 0.9, i / RATE)[1] is not None
    last = 29 / RATE
    assert thesis.on_box(State.TRACKING, None, SIZE, 0.1, last)[0] == [Event.OBJECT_LOST]
    events, target = planner.on_box(State.TRACKING, None, SIZE, 0.1, last + 0.05)  # a bad frame
    assert events == [] and np.allclose(target.pose[:3, 3], HOME + [0, 0, CFG.target.lift], atol=0.003)
    assert planner.on_tick(State.TRACKING, last + 0.05 + EST.gap_after / 2) == ([], None)  # boxes still come
    for t in last + np.linspace(0.3, EST.gap_horizon - 0.05, 8):  # no box at all: the arm hides the hand
        events, target = planner.on_tick(State.TRACKING, t)
        assert events == [] and np.linalg.norm(target.pose[:3, 3] - HOME - [0, 0, CFG.target.lift]) < 0.003
    assert planner.on_tick(State.TRACKING, last + EST.gap_horizon + 0.05) == ([Event.OBJECT_LOST], None)


def test_predicting_planner_aims_where_the_hand_will_be():
    planner = PosePlanner.from_config(with_values(CFG, {"estimator.predict": True, "estimator.model": "cv"}), DESK)
    velocity = np.array([0.0, 0.35, 0.0])  # across the arm's workspace, through HOME after 1 s
    for i in range(int(2 * RATE)):
        t = i / RATE
        _, target = planner.on_box(State.TRACKING, _box(HOME + velocity * (t - 1.0)), SIZE, 0.9, t)
    ahead = HOME + velocity * (t - 1.0 + EST.lead) + [0, 0, CFG.target.lift]
    assert np.linalg.norm(target.pose[:3, 3] - ahead) < 0.01


def _reach(model: str, seed: int) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """Minimum-jerk reaches (the scene's hand moves) of 0.15-0.35 m at 0.35 m/s mean in random
    directions, each from 1.5 s still to 2 s still, noisy boxes at the camera rate: (t, the
    prediction lead ahead, the true hand, the move's end) per box."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(6):
        est = HandEstimator(dataclasses.replace(EST, model=model))
        direction = np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a), 0.0])
        length = rng.uniform(0.15, 0.35)
        start, end, duration = HOME, HOME + length * direction, length / 0.35
        for i in range(int((3.5 + duration) * RATE)):
            t = 100.0 * k + i / RATE
            tau = np.clip((t - 100.0 * k - 1.5) / duration, 0.0, 1.0)
            true = start + (tau**3 * (10 - 15 * tau + 6 * tau * tau)) * (end - start)
            est.update(true + rng.normal(0.0, NOISE, 3), t)
            out.append((tau, est.predict(t, ahead=EST.lead).position, true, end, direction))
    return out


def test_min_jerk_prediction_does_not_overshoot_the_end_of_a_movement():
    beyond = [float((pred - end) @ u) for _, pred, _, end, u in _reach("min_jerk", 5)]
    assert max(beyond) < 0.02  # 2 cm: the noise and the fit
    assert max(float((pred - end) @ u) for _, pred, _, end, u in _reach("cv", 5)) > 0.05  # cv overshoots


def test_min_jerk_targets_stay_within_reactive_thr_of_a_resting_hand():
    errors = [np.linalg.norm(pred - true) for tau, pred, true, _, _ in _reach("min_jerk", 6) if tau in (0.0, 1.0)]
    assert max(errors) < CFG.target.reactive_thr


def test_min_jerk_prediction_leads_in_the_second_half_of_a_movement():
    late = [(pred, true, end) for tau, pred, true, end, _ in _reach("min_jerk", 7) if 0.6 <= tau < 1.0]
    ahead = np.median([np.linalg.norm(pred - end) for pred, _, end in late])
    held = np.median([np.linalg.norm(true - end) for _, true, end in late])
    assert ahead < 0.5 * held  # nearer the end than the hand is now
