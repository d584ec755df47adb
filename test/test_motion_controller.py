"""The simulated controller refuses what a real Panda would reject, and stops as its mode says.

Refused: a value that is not finite, a position outside the joint range, a velocity or an
acceleration beyond the Panda's limits, a jump where the command takes over. A refused command
moves nothing; the arm stops (``sim``: braking within the limits; ``franka``: holding the
measured position, as joint_trajectory_controller does on an empty trajectory).
"""

import numpy as np
import pytest

from handover import config
from handover.motion.controller import SimulatedController
from handover.motion.robot import PandaRobot
from handover.motion.timing import Limits, Splice, Trajectory, hold, time_parameterize

CFG = config.load().motion
ROBOT = PandaRobot(CFG)
HOME = np.asarray(CFG.home)
LIMITS = Limits.from_config(CFG)


def controller(mode: str = "sim") -> SimulatedController:
    return SimulatedController(CFG, ROBOT.lower, ROBOT.upper, mode=mode)


def move(to: np.ndarray, start: np.ndarray = HOME) -> Trajectory:
    return time_parameterize(np.array([start, to]), LIMITS, CFG.timing)


def line(step: np.ndarray, duration: float, n: int = 11) -> Trajectory:
    """From home by ``step`` in ``duration`` along a straight line, constant velocity inside."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    v = np.repeat((step / duration)[None, :], n, axis=0)
    v[[0, -1]] = 0.0
    return Trajectory(np.linspace(0.0, duration, n), HOME + s * step, v, np.zeros((n, 7)))


def test_a_trajectory_sent_ahead_leaves_the_running_one_in_force_until_its_start():
    a, b, c = (hold(HOME + k) for k in (0.1, 0.2, 0.3))
    played = Splice()
    played.put(a, 0.0)
    played.put(b, 2.0)  # ahead of its start
    assert played.sample(1.9)[0] == pytest.approx(HOME + 0.1)
    assert played.sample(2.0)[0] == pytest.approx(HOME + 0.2)
    played.put(c, 1.5)  # replaces b, which had not begun
    assert played.sample(3.0)[0] == pytest.approx(HOME + 0.3)
    assert played.sample(1.0)[0] == pytest.approx(HOME + 0.1)
    played.prune(1.6)  # a is over
    assert played.sample(1.0) is None
    assert played.end == 1.5


def test_the_planners_trajectories_are_accepted_and_played_to_their_end():
    sim = controller()
    traj = move(HOME + 0.3)
    assert sim.command(traj, 0.0, 0.0) is None
    np.testing.assert_allclose(sim.state(traj.duration + 0.1)[0], HOME + 0.3)


def test_a_clock_gone_back_finds_the_arm_where_its_earliest_command_kept_begins():
    """A bag that restarts takes the sim clock back before every command kept: the controller
    reports where the earliest one begins (and takes new commands), never a crash."""
    sim = controller()
    first, second, third = move(HOME + 0.3), move(HOME + 0.5, HOME + 0.3), move(HOME, HOME + 0.5)
    t = 1.0
    for traj in (first, second, third):
        assert sim.command(traj, t, t) is None
        t += traj.duration
    q, v = sim.state(0.0)  # before all: the books kept the second and the third only
    np.testing.assert_allclose(q, HOME + 0.3)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    assert sim.command(move(HOME, q), 0.5, 0.5) is None


SPIN_UP = Trajectory(
    np.array([0.0, 0.01]), np.array([HOME, HOME]), np.array([np.zeros(7), np.ones(7)]), np.zeros((2, 7))
)


@pytest.mark.parametrize(
    ("why", "traj"),
    [
        ("not finite", line(np.full(7, np.nan), 1.0)),
        ("outside the Panda's range", line(np.array([0, 2.8, 0, 0, 0, 0, 0]), 5.0)),
        ("velocity", line(np.full(7, 0.5), 0.1)),  # 5 rad/s
        ("acceleration", SPIN_UP),  # 0 -> 1 rad/s in 10 ms
    ],
    ids=["nan", "range", "velocity", "acceleration"],
)
@pytest.mark.parametrize("mode", ["sim", "franka"])
def test_a_command_a_panda_rejects_is_refused_and_moves_nothing(why, traj, mode):
    sim = controller(mode)
    refused = sim.command(traj, 1.0, 1.0)
    assert refused is not None and why in refused
    for t in (1.0, 1.5, 3.0):
        np.testing.assert_allclose(sim.state(t)[0], HOME)


def test_a_command_that_jumps_from_the_running_one_is_refused_and_the_arm_stops():
    sim = controller("franka")
    assert sim.command(move(HOME + 0.5), 0.0, 0.0) is None
    q = sim.state(0.3)[0]
    refused = sim.command(move(HOME + 0.2, start=HOME + 0.2), 0.3, 0.3)
    assert refused is not None and "rad from the running command" in refused
    np.testing.assert_allclose(sim.state(0.6), (q, np.zeros(7)))


def test_an_empty_trajectory_brakes_in_sim_and_holds_at_once_in_franka_mode():
    traj = move(HOME + 0.5)
    braking, holding = controller("sim"), controller("franka")
    for sim in (braking, holding):
        sim.command(traj, 0.0, 0.0)
        sim.command(None, 0.3, 0.3)
    q, v = traj.sample(0.3)
    assert np.max(np.abs(v)) > 0.1
    np.testing.assert_allclose(holding.state(0.31), (q, np.zeros(7)))
    assert np.max(np.abs(braking.state(0.31)[1])) > 0.05  # still decelerating
    assert np.max(np.abs(braking.state(1.0)[1])) == 0.0


def test_franka_mode_joins_a_later_first_point_from_the_arms_state():
    """ros_control interpolates from where the arm is to a first point after the start."""
    sim = controller("franka")
    traj = move(HOME + 0.2)
    later = Trajectory(traj.times + 0.1, traj.positions, traj.velocities, traj.accelerations)
    assert sim.follow(later, 1.0, 1.0, stamped=True) is None
    np.testing.assert_allclose(sim.state(1.0)[0], HOME)
    np.testing.assert_allclose(sim.state(1.1 + traj.duration)[0], HOME + 0.2)
    assert sim.end_time() == pytest.approx(1.1 + traj.duration)


def test_franka_mode_refuses_a_trajectory_wholly_in_the_past():
    sim = controller("franka")
    refused = sim.follow(move(HOME + 0.2), 0.0, 10.0, stamped=True)
    assert refused is not None and "before now" in refused
    np.testing.assert_allclose(sim.state(11.0)[0], HOME)


def test_a_width_that_is_not_finite_leaves_the_fingers_where_they_are():
    sim = controller()
    assert sim.grip(0.01, 0.0) is None
    refused = sim.grip(float("nan"), 0.2)
    assert refused is not None and "not finite" in refused
    assert sim.finger(5.0) == pytest.approx(0.01)
