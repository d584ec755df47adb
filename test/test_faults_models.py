"""Fault models on real scene frames: what each fault does to the stream and the image,
judged against the scene's ground truth, and the command checker's refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handover import config
from handover.faults import FAULTS, FaultInjector, Frame
from handover.motion.planner import MotionPlanner
from handover.motion.timing import Trajectory
from handover.perception.hands import MediaPipeHandDetector
from handover.safety.commands import CommandChecker, stop_time
from handover.scene import Scene

CFG = config.load()
F = dataclasses.replace(CFG.faults, onset_state="", onset_delay=0.5, duration=1.0)
RATE = CFG.scene.rate


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene(CFG, "N", "jenga", "rest15", seed=1, duration=3.0)


@pytest.fixture(scope="module")
def frames(scene):
    """Three seconds of frames: the hand rests at its first mark."""
    out = []
    for i in range(scene.n_frames):
        rgb, depth_mm, gt = scene.frame(i)
        out.append((Frame(scene.stamp(i), rgb, depth_mm.astype(np.float32) / 1000.0), gt))
    return out


def play(frames, *active, cfg=F):
    inj = FaultInjector(cfg, active)
    sent = [f for frame, _ in frames for f in inj.push(frame)]
    return inj, sent


def in_window(t: float) -> bool:
    t0 = F.onset_delay
    return t0 <= t < t0 + F.duration


def test_unknown_fault_is_refused():
    with pytest.raises(ValueError, match="unknown faults"):
        FaultInjector(F, ["dropout", "cosmic_ray"])


def test_no_fault_passes_every_frame_untouched(frames):
    _, sent = play(frames)
    assert [f.stamp for f in sent] == [f.stamp for f, _ in frames]
    assert all(s is f for s, (f, _) in zip(sent, frames, strict=True))


def test_dropout_loses_exactly_the_window(frames):
    _, sent = play(frames, "dropout")
    t0 = frames[0][0].stamp
    lost = [f.stamp for f, _ in frames if in_window(f.stamp - t0)]
    assert len(lost) == pytest.approx(F.duration * RATE, abs=1)
    assert [f.stamp for f in sent] == [f.stamp for f, _ in frames if not in_window(f.stamp - t0)]


def test_burst_delays_but_loses_nothing(frames):
    _, sent = play(frames, "burst")
    assert [f.stamp for f in sent] == [f.stamp for f, _ in frames]  # all of them, in order


def test_reorder_shuffles_within_windows_and_loses_nothing(frames):
    _, sent = play(frames, "reorder")
    stamps = [f.stamp for f in sent]
    assert sorted(stamps) == [f.stamp for f, _ in frames]
    assert stamps != sorted(stamps)
    moved = [i for i, (a, b) in enumerate(zip(stamps, sorted(stamps), strict=True)) if a != b]
    assert max(moved) - min(moved) < F.duration * RATE + F.reorder_window


def test_hand_region_covers_the_hand_not_the_desk(frames):
    inj = FaultInjector(F, ["depth_nan"])
    frame, gt = frames[0]
    mask = inj.hand_region(frame.depth)
    u, v = np.round(gt.knuckle_px).astype(int)
    assert mask[v, u], "the palm centre is not in the hand region"
    kp = np.round(gt.keypoints_px).astype(int)
    inside = [mask[y, x] for x, y in kp if 0 <= x < mask.shape[1] and 0 <= y < mask.shape[0]]
    assert np.mean(inside) > 0.8
    assert mask.mean() < 0.2, "the desk counted as hand"
    desk = inj.desk_depth(frame.depth)
    far = ~mask & (frame.depth > 0)
    assert np.median(np.abs(desk[far] - frame.depth[far])) < 0.005  # the plane fits the desk to mm


@pytest.mark.parametrize(
    ("fault", "check"),
    [
        ("depth_nan", np.isnan),
        ("depth_zero", lambda d: d == 0),
        ("depth_saturated", lambda d: d == np.float32(F.saturated_depth)),
    ],
)
def test_bad_depth_over_the_hand_only(frames, fault, check):
    inj, sent = play(frames, fault)
    frame, gt = frames[int((F.onset_delay + 0.1) * RATE)]
    bad = next(f for f in sent if f.stamp == frame.stamp)
    u, v = np.round(gt.knuckle_px).astype(int)
    assert check(bad.depth[v, u])
    untouched = ~inj.hand_region(frame.depth)
    np.testing.assert_array_equal(bad.depth[untouched], frame.depth[untouched])
    assert not np.isnan(frame.depth).any(), "the input frame was modified"
    before = next(f for f in sent if f.stamp < frame.stamp)
    assert not check(before.depth[v, u]), "damaged outside the fault window"


def test_labels_size_and_tf(frames):
    for fault, field, bad in [
        ("encoding", "colour_encoding", F.wrong_colour_encoding),
        ("encoding", "depth_encoding", F.wrong_depth_encoding),
        ("info_size", "info_scale", F.info_scale),
        ("tf_jump", "camera_offset", tuple(F.tf_jump)),
        ("tf_gap", "tf", False),
    ]:
        inj, sent = play(frames, fault)
        t0 = frames[0][0].stamp
        values = {getattr(f, field) for f in sent if in_window(f.stamp - t0)}
        assert values == {bad}, fault
        assert getattr(sent[0], field) != bad
        assert inj.tf_faults == (fault in ("tf_jump", "tf_gap"))


def test_second_hand_and_hand_leaving_as_mediapipe_sees_them(frames):
    frame, _ = frames[0]
    inj = FaultInjector(F, ["second_hand"])
    two = inj.damage(frame)
    one = inj.hand_region(frame.depth).sum()
    assert 1.7 * one < inj.hand_region(two.depth).sum() <= 2.05 * one  # a second hand-sized region
    gone = FaultInjector(F, ["hand_leaves"]).damage(frame)
    assert inj.hand_region(gone.depth).sum() < 0.02 * one
    two_hands = dataclasses.replace(CFG.perception.hands, num_hands=2)
    detector = MediaPipeHandDetector(two_hands)
    try:
        assert detector.detect(frame.rgb, 0.0) is not None
        assert detector.detect(gone.rgb, 1.0) is None, "MediaPipe still sees the erased hand"
        assert detector.detect(frame.rgb, 2.0) is not None
    finally:
        detector.close()


def test_every_fault_named_in_the_config_comment_exists():
    text = config.default_path().read_text()
    line = next(x for x in text.splitlines() if x.strip().startswith("active:") and "dropout" in x)
    assert set(line.split("injects:")[1].split()) == set(FAULTS)


# -- the command checker -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(CFG.motion)


def test_checker_accepts_planned_commands_and_replans(planner):
    checker = CommandChecker(CFG, planner.robot.lower, planner.robot.upper)
    home = planner.robot.home
    goal = home + np.array([0.4, 0.2, -0.2, 0.3, 0.1, -0.2, 0.3])
    first = planner.to_joints(home, np.zeros(7), goal)
    assert checker.check(first, 0.0) == []
    q, v = first.sample(0.3)
    assert checker.check(planner.to_joints(q, v, home), 0.3) == []  # a replan from mid-motion
    assert checker.check(None, 0.5) == []
    assert checker.violations == [] and checker.commands == 3


def test_checker_refuses_what_a_person_would_feel(planner):
    checker = CommandChecker(CFG, planner.robot.lower, planner.robot.upper)
    home = planner.robot.home
    traj = planner.to_joints(home, np.zeros(7), home + 0.3)
    fast = dataclasses.replace(traj, times=traj.times * 0.5, velocities=traj.velocities * 2)
    assert any("velocity" in v for v in checker.check(fast, 0.0))
    checker = CommandChecker(CFG, planner.robot.lower, planner.robot.upper)
    checker.check(traj, 0.0)
    q, v = traj.sample(traj.duration / 2)
    jerk = Trajectory(np.array([0.0, 1.0]), np.array([q, q]), np.zeros((2, 7)), np.zeros((2, 7)))
    assert any("jumps" in x for x in checker.check(jerk, traj.duration / 2))
    out = home.copy()
    out[3] = 0.5  # joint 4 must stay below -0.07 rad
    still = np.zeros((1, 7))
    assert any("range" in x for x in checker.check(Trajectory(np.zeros(1), out[None], still, still), 9.0))
    assert len(checker.violations) == 3  # the jump, the range and the start far from the running command


def test_stop_time_from_joint_speeds():
    t = np.arange(0, 2, 0.01)
    speed = np.clip(1.0 - (t - 1.0) * 4, 0, 1)  # brakes from t=1 to t=1.25
    assert stop_time(t, speed, 1.0, 0.01) == pytest.approx(0.25, abs=0.011)
    assert stop_time(t, np.ones_like(t), 1.0, 0.01) is None
