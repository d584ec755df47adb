"""The separation monitor in the motion loop, played without ROS: a hand lunging at the moving
arm brakes it within the limits before any contact, and the handover resumes once the hand is
still; near the hand the arm moves at the reduced tool speed; far from it nothing changes."""

from __future__ import annotations

import numpy as np
import pytest
from test_motion_strategies import BASE, DT, A, Loop

from handover.fsm import Event, State
from handover.motion.planner import MotionPlanner
from handover.safety.arm import ArmGeometry
from handover.safety.person import hand_spheres

SAFETY = BASE.safety
FRAME_PERIOD = 1.0 / 30.0  # [s] the camera's frames
# A flat right hand in panda_link0's axes [m], palm down on x-y, fingers along +x: the wrist at
# the origin, the knuckles 9 cm ahead, 2 cm apart, each finger's joints 2.5 cm apart.
_KEYPOINTS = np.zeros((21, 3))
_KEYPOINTS[1:5] = [[0.03, 0.03 + 0.015 * i, 0.0] for i in range(4)]
for _f, _y in enumerate((0.03, 0.01, -0.01, -0.03)):
    _KEYPOINTS[5 + 4 * _f : 9 + 4 * _f] = [[0.09 + 0.025 * j, _y, 0.0] for j in range(4)]
PALM_UNDER_A = A[:3, 3] - [0.0, 0.0, 0.06]  # the object (the target) stands on the palm


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(BASE.motion)


def hand_at(palm: np.ndarray, velocity: np.ndarray, stamp: float):
    """The hand's geometry with its palm centre (wrist and knuckles' mean) at ``palm``."""
    centre = _KEYPOINTS[[0, 5, 9, 13, 17]].mean(axis=0)
    return hand_spheres(_KEYPOINTS - centre + palm, velocity, "panda_link0", stamp, SAFETY.person)


class HandLoop(Loop):
    """The loop with a camera that sees the hand at ``hand(t) -> (palm, velocity)`` every frame."""

    def __init__(self, planner, hand, values: dict | None = None):
        self.hand, self._next_frame, self.person = hand, 0.0, None
        self.geometry = ArmGeometry(planner.robot)
        super().__init__(planner, values=values)

    def run(self, seconds: float, until: str | None = None) -> None:
        for _ in range(round(seconds / DT)):
            if self.hand is not None and self.now + DT >= self._next_frame:
                self._next_frame += FRAME_PERIOD
                self.person = hand_at(*self.hand(self.now), self.now)
                self.policy.on_person(self.person)
            super().run(DT)
            if until is not None and until in self.events:
                return

    def gap(self) -> float:
        """[m] the nearest capsule but the gripper's to the hand's spheres, now."""
        d = self.geometry.distances(self.sim.state(self.now)[0], self.person)
        return float(np.min(d[~self.geometry.gripper]))

    def tcp_speed(self) -> float:
        q, v = self.sim.state(self.now)
        return float(np.linalg.norm(self.policy.robot.tcp_jacobian(q) @ v))


def test_a_hand_lunging_at_the_moving_arm_stops_it_before_contact_then_the_handover_resumes(planner):
    lunge = (0.35, 0.6)  # [s] the hand leaves the palm position toward the arm, then rests where it got
    speed = 1.5  # [m/s]

    def hand(t: float):
        if t < lunge[0]:
            return PALM_UNDER_A, np.zeros(3)
        arm = loop.policy.robot.tcp(loop.sim.state(min(t, lunge[1]))[0])[:3, 3]
        if t < lunge[1]:
            toward = (arm - PALM_UNDER_A) / np.linalg.norm(arm - PALM_UNDER_A)
            return PALM_UNDER_A + toward * speed * (t - lunge[0]), toward * speed
        return PALM_UNDER_A, np.zeros(3)  # back under the object, offered again

    loop = HandLoop(planner, hand)
    loop.target(A)
    loop.run(0.3)
    assert loop.tcp_speed() > 0.05 and Event.PROTECTIVE_STOP not in loop.events
    sent = len(loop.commands)
    gaps = []
    for _ in range(round(0.6 / DT)):
        loop.run(DT)
        gaps.append(loop.gap())
        if Event.PROTECTIVE_STOP in loop.events:
            break
    assert Event.PROTECTIVE_STOP in loop.events, "the lunge did not stop the arm"
    assert loop.fsm.state is State.MOVING  # a notice: no state changes
    brake = loop.commands[-1]
    assert len(loop.commands) == sent + 1 and brake is not None, "the stop is no braking trajectory"
    np.testing.assert_array_equal(brake.velocities[-1], 0.0)
    loop.run(brake.duration + BASE.motion.timing.command_lead + 2 * DT)  # it starts a lead after the tick
    assert loop.tcp_speed() < 1e-6, "the arm did not come to rest"
    assert min(gaps) > 0.0, "an arm link touched the hand"
    loop.run(5.0, until=Event.PROTECTIVE_RESUME)
    assert Event.PROTECTIVE_RESUME in loop.events
    resumed = loop.events.index(Event.PROTECTIVE_RESUME)
    assert Event.MOTION_STARTED in loop.events[resumed:]
    loop.run(15.0, until=Event.TARGET_REACHED)
    assert Event.TARGET_REACHED in loop.events
    assert np.linalg.norm(loop.tcp_track[-1] - A[:3, 3]) < BASE.motion.target_reached


def test_near_the_hand_the_tool_keeps_the_reduced_speed(planner):
    loop = HandLoop(planner, lambda t: (PALM_UNDER_A, np.zeros(3)))
    loop.target(A)
    speeds = []
    for _ in range(round(15.0 / DT)):
        loop.run(DT)
        speeds.append(loop.tcp_speed())
        if Event.TARGET_REACHED in loop.events:
            break
    assert Event.TARGET_REACHED in loop.events
    assert Event.PROTECTIVE_STOP not in loop.events
    assert max(speeds) <= SAFETY.separation.reduced_speed * 1.01


FAR = (np.array([-1.5, 1.5, 0.2]), np.zeros(3))  # a palm behind the robot, 2 m from the arm


def test_no_person_seen_yet_means_the_reduced_speed_and_one_far_away_full_speed(planner):
    """A target that comes before the hand's geometry (a subscription connecting late) is
    approached at the reduced speed; the person seen far away lifts the limit."""
    unseen = Loop(planner)
    unseen.target(A)
    assert unseen.policy.separation.verdict.tool_speed_limit == BASE.safety.separation.reduced_speed
    far = HandLoop(planner, lambda t: FAR)
    far.target(A)
    assert unseen.commands[0].duration > 1.1 * far.commands[0].duration


def test_far_from_the_hand_the_plan_is_untouched(planner):
    watched = HandLoop(planner, lambda t: FAR)
    unwatched = Loop(planner, values={"safety.separation.enabled": False})
    for loop in (watched, unwatched):
        loop.target(A)
        loop.run(8.0, until=Event.TARGET_REACHED)
    assert watched.policy.separation.verdict.tool_speed_limit is None
    assert not {Event.PROTECTIVE_STOP, Event.PROTECTIVE_RESUME} & set(watched.events)
    assert len(watched.commands) == len(unwatched.commands)
    np.testing.assert_allclose(watched.commands[0].positions, unwatched.commands[0].positions)
    assert watched.commands[0].duration == unwatched.commands[0].duration


def test_switched_off_the_monitor_leaves_the_plans_as_they_were(planner):
    near = (PALM_UNDER_A, np.zeros(3))
    off = HandLoop(planner, lambda t: near, values={"safety.separation.enabled": False})
    unwatched = HandLoop(planner, lambda t: FAR)  # full speed: the person is seen far away
    for loop in (off, unwatched):
        loop.target(A)
        loop.run(8.0, until=Event.TARGET_REACHED)
    assert off.policy.separation.verdict is None
    assert off.commands[0].duration == unwatched.commands[0].duration
    assert (
        np.max(
            np.linalg.norm(
                [
                    planner.robot.tcp_jacobian(q) @ v
                    for q, v in zip(off.commands[0].positions, off.commands[0].velocities, strict=True)
                ],
                axis=1,
            )
        )
        > SAFETY.separation.reduced_speed
    )
