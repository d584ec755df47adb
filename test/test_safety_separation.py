"""The separation monitor against hand-computed cases: S_p, and the zone and tool speed limit
for a hand far, in the handover zone, at the palm, lunging, touching a link, and hidden."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from handover import config
from handover.motion.robot import PandaRobot
from handover.motion.timing import Limits
from handover.safety.arm import ArmGeometry
from handover.safety.contact import iso_effective_mass, permitted_contact_speed
from handover.safety.person import PersonGeometry
from handover.safety.separation import SeparationMonitor, Zone, protective_separation

CFG = config.load().safety
S = CFG.separation
HOME = np.array(config.load().motion.home)
TCP = np.array([0.307, 0.0, 0.487])  # the TCP at home; the fingers' capsules end there, 5.5 cm either side
REST = np.zeros(7)
FAR, ZONE = (2.5, 0.0, 0.3), (1.0, 0.0, 0.5)
PALM = tuple(TCP - [0.0, 0.0, 0.1])  # 6.9 cm below the fingers, the flange 14.5 cm above it


@pytest.fixture(scope="module")
def arm() -> ArmGeometry:
    return ArmGeometry(PandaRobot(config.load().motion))


def hand(centre, velocity=(0.0, 0.0, 0.0), stamp: float = 0.0, radius: float = 0.03) -> PersonGeometry:
    c = np.array([centre], dtype=float)
    return PersonGeometry(c, np.array([radius]), c[0], np.array(velocity, dtype=float), "panda_link0", stamp)


def test_protective_separation_by_hand():
    s = dataclasses.replace(S, reaction_time=0.3, stop_time=0.4, intrusion=0.05, robot_uncertainty=0.01)
    # 1.6 (0.3 + 0.4) + 0.5 x 0.3 + 0.5 x 0.4 / 2 + 0.05 + 0.01
    assert protective_separation(1.6, 0.5, s) == pytest.approx(1.12 + 0.15 + 0.1 + 0.06)
    assert protective_separation(0.0, 0.0, s) == pytest.approx(0.06)
    np.testing.assert_allclose(protective_separation(np.array([0.0, 1.6]), np.array([0.0, 0.5]), s), [0.06, 1.43])


def test_the_home_pose_matches_the_figures_used_here(arm):
    np.testing.assert_allclose(arm.robot.tcp(HOME)[:3, 3], TCP, atol=1e-3)


def test_far_is_free_at_the_profile_speed(arm):
    v = SeparationMonitor(CFG, arm).update(HOME, REST, hand(FAR), 0.0)
    assert (v.zone, v.tool_speed_limit) == (Zone.FREE, None)
    assert v.separation > v.s_p == pytest.approx(protective_separation(S.human_speed, 0.0, S))


def test_no_person_seen_yet_is_the_reduced_zone_and_one_seen_far_away_is_free(arm):
    """Full speed needs the person seen far away: a target can come before the hand's geometry."""
    monitor = SeparationMonitor(CFG, arm)
    v = monitor.update(HOME, REST, None, 0.0)
    assert (v.zone, v.tool_speed_limit, v.nearest) == (Zone.REDUCED, S.reduced_speed, "")
    assert monitor.update(HOME, REST, hand(FAR, stamp=1.0), 1.0).zone is Zone.REDUCED  # laxer only once clear ...
    later = 1.0 + S.resume_after
    assert monitor.update(HOME, REST, hand(FAR, stamp=later), later).zone is Zone.FREE  # ... for resume_after


def test_inside_the_default_separation_is_the_reduced_zone(arm):
    v = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE), 0.0)
    assert (v.zone, v.tool_speed_limit) == (Zone.REDUCED, S.reduced_speed)
    assert CFG.contact.contact_distance < v.separation < protective_separation(S.human_speed, 0.0, S)
    assert v.separation == pytest.approx(arm.distances(HOME, hand(ZONE)).min())
    # the hand moving away does not count: its speed is floored at 0
    assert SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE, (1.5, 0, 0)), 0.0).zone is Zone.REDUCED


def test_at_the_palm_the_tool_keeps_the_permitted_contact_speed(arm):
    v = SeparationMonitor(CFG, arm).update(HOME, REST, hand(PALM), 0.0)
    assert (v.zone, v.tool_speed_limit) == (Zone.CONTACT, S.reduced_speed)
    assert v.nearest not in ("panda_hand", "panda_leftfinger", "panda_rightfinger"), "the gripper is exempt here"
    fast = dataclasses.replace(CFG, separation=dataclasses.replace(S, reduced_speed=5.0))
    v = SeparationMonitor(fast, arm).update(HOME, REST, hand(PALM), 0.0)
    # ISO's M/2 + m_L is the heavier mass at home (test_safety_contact): the slower speed
    expected = permitted_contact_speed(CFG.contact, iso_effective_mass(arm.robot, CFG.contact.object_mass))
    assert v.tool_speed_limit == pytest.approx(expected)
    assert 0.3 < expected < 1.0


def test_the_gripper_touching_the_palm_is_no_stop(arm):
    person = hand(TCP - [0.0, 0.0, 0.03], radius=0.05)
    d = arm.distances(HOME, person)
    assert d[arm.gripper].min() < S.clearance < d[~arm.gripper].min()
    assert SeparationMonitor(CFG, arm).update(HOME, REST, person, 0.0).zone is Zone.CONTACT


def test_a_link_inside_the_clearance_stops_the_arm_at_rest(arm):
    gap = S.clearance / 2
    person = hand((-0.165 - 0.09 - 0.03 - gap, 0.0, 0.615))  # behind panda_link4's capsule
    v = SeparationMonitor(CFG, arm).update(HOME, REST, person, 0.0)
    assert (v.zone, v.tool_speed_limit, v.nearest) == (Zone.STOP, 0.0, "panda_link4")
    assert v.separation == pytest.approx(gap, abs=1e-4)
    assert "clearance" in v.reason


def test_a_lunge_at_the_arm_stops_it(arm):
    lunge = hand((0.9, 0.0, 0.5), velocity=(-1.5, 0.0, 0.0))
    moving = np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.0, 0.0])
    v = SeparationMonitor(CFG, arm).update(HOME, moving, lunge, 0.0)
    assert (v.zone, v.tool_speed_limit) == (Zone.STOP, 0.0)
    assert v.separation < v.s_p and v.s_p > 1.5 * (S.reaction_time + S.stop_time)
    # the same hand at rest is the reduced zone
    assert SeparationMonitor(CFG, arm).update(HOME, moving, hand((0.9, 0.0, 0.5)), 0.0).zone is Zone.REDUCED


def test_at_the_palm_only_a_fast_closing_link_stops_the_arm(arm):
    """Power and force limiting governs the contact zone: the flange 14.5 cm above a hand rising
    at 0.3 m/s is inside S_p but slower than the permitted contact speed; at 1 m/s it is a stop."""
    slow = SeparationMonitor(CFG, arm).update(HOME, REST, hand(PALM, (0.0, 0.0, 0.3)), 0.0)
    assert slow.zone is Zone.CONTACT and slow.separation < slow.s_p
    assert SeparationMonitor(CFG, arm).update(HOME, REST, hand(PALM, (0.0, 0.0, 1.0)), 0.0).zone is Zone.STOP


def test_resume_only_after_clear_for_resume_after(arm):
    m = SeparationMonitor(CFG, arm)
    lunge, rest = hand((0.9, 0.0, 0.5), (-1.5, 0.0, 0.0)), hand(ZONE)
    assert m.update(HOME, REST, lunge, 0.0).zone is Zone.STOP
    for t in np.arange(0.05, S.resume_after - 0.01, 0.05):
        v = m.update(HOME, REST, dataclasses.replace(rest, stamp=t), t)
        assert (v.zone, v.tool_speed_limit) == (Zone.STOP, 0.0), t
    assert "held" in v.reason
    assert m.update(HOME, REST, dataclasses.replace(lunge, stamp=0.45), 0.45).zone is Zone.STOP  # again: clock restarts
    assert m.update(HOME, REST, dataclasses.replace(rest, stamp=0.5), 0.5).zone is Zone.STOP
    assert m.update(HOME, REST, dataclasses.replace(rest, stamp=0.9), 0.9).zone is Zone.STOP
    v = m.update(HOME, REST, dataclasses.replace(rest, stamp=1.0), 0.5 + S.resume_after + 0.01)
    assert (v.zone, v.tool_speed_limit) == (Zone.REDUCED, S.reduced_speed)


def test_an_old_geometry_is_held_grown_by_the_hand_speed_times_its_age(arm):
    fresh = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE), 0.0)
    young = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE), S.stale_after - 0.01)
    assert young.separation == pytest.approx(fresh.separation)
    age = S.forget_after - 0.01
    resting = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE, (0.0, S.stale_speed_floor, 0.0)), age)
    assert resting.zone is Zone.REDUCED, "a hand hidden at rest does not stop the arm"
    assert resting.separation == pytest.approx(fresh.separation - S.stale_margin)
    slow = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE, (0.0, S.stale_speed_floor + 0.05, 0.0)), age)
    assert slow.separation == pytest.approx(fresh.separation - S.stale_margin - 0.05 * age)
    moving = SeparationMonitor(CFG, arm).update(HOME, REST, hand(ZONE, (0.0, 0.5, 0.0)), age)
    assert moving.separation == pytest.approx(fresh.separation - S.max_growth), "capped"


def test_a_hand_unseen_for_forget_after_no_longer_holds_the_arm_stopped(arm):
    """A hand lost while it moved, its grown geometry around a link: a stop; once it has not been
    seen for forget_after, the arm may move on at the reduced speed (as before any person)."""
    monitor = SeparationMonitor(CFG, arm)
    lost = hand((-0.165 - 0.09 - 0.03 - S.clearance / 2, 0.0, 0.615), (0.0, 0.5, 0.0))  # behind panda_link4
    assert monitor.update(HOME, REST, lost, S.stale_after + 0.1).zone is Zone.STOP
    assert monitor.update(HOME, REST, lost, S.forget_after - 0.01).zone is Zone.STOP
    assert monitor.update(HOME, REST, lost, S.forget_after + 0.01).zone is Zone.STOP  # held until clear ...
    forgotten = monitor.update(HOME, REST, lost, S.forget_after + 0.01 + S.resume_after)  # ... for resume_after
    assert forgotten.zone is Zone.REDUCED, forgotten.reason
    assert forgotten.tool_speed_limit == pytest.approx(S.reduced_speed)


def test_a_non_finite_joint_state_time_or_person_is_a_stop(arm):
    q = HOME.copy()
    q[2] = np.nan
    assert SeparationMonitor(CFG, arm).update(q, REST, hand(FAR), 0.0).zone is Zone.STOP
    assert SeparationMonitor(CFG, arm).update(HOME, REST, hand(FAR), np.nan).zone is Zone.STOP
    lost = hand((np.nan, 0.0, 0.3))
    assert SeparationMonitor(CFG, arm).update(HOME, REST, lost, 0.0).zone is Zone.STOP, "NaN distances compare False"
    assert SeparationMonitor(CFG, arm).update(HOME, REST, hand(FAR, (np.inf, 0, 0)), 0.0).zone is Zone.STOP


def test_the_stop_time_covers_every_profile_stop():
    """T_s is the longest stop stop_trajectory makes: from the top speeds of the fastest profile."""
    motion = config.load().motion
    for profile in ("fast", "thesis"):
        limits = Limits.from_config(motion, profile)
        assert S.stop_time >= float(np.max(limits.velocity / limits.acceleration)) - 0.005, profile


def test_descending_at_the_reduced_speed_reaches_the_contact_zone_without_a_stop(arm):
    """The gripper going down at 0.25 m/s onto a resting hand: reduced speed, then the contact
    zone, never a stop on the way (S_p at that speed is inside the contact distance)."""
    robot = arm.robot
    jac = pin.computeFrameJacobian(robot.model, robot.model.createData(), HOME, robot.tcp_id, pin.LOCAL_WORLD_ALIGNED)
    dq = np.linalg.pinv(jac[:3]) @ np.array([0.0, 0.0, -S.reduced_speed])
    assert arm.tool_speed(HOME, dq) == pytest.approx(S.reduced_speed)
    m = SeparationMonitor(CFG, arm)
    tips = TCP[2] - 0.015  # the fingers' capsules reach 1.5 cm below the TCP
    for i, gap in enumerate(np.arange(0.4, 0.0, -0.01)):
        v = m.update(HOME, dq, hand((TCP[0], 0.0, tips - gap - 0.03), stamp=0.1 * i), 0.1 * i)
        assert v.zone is not Zone.STOP, (gap, v.reason)
        if gap > CFG.contact.contact_distance + 0.005:
            assert v.zone is Zone.REDUCED, gap
    assert v.zone is Zone.CONTACT
