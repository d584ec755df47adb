"""The MoveIt stand-in's safety rules: limits, collisions, the stop, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from handover import config
from handover.motion.planner import MotionPlanner, PlanningError
from handover.motion.robot import HALF_TURN, JOINT_POSE_FRAMES, panda_files
from handover.motion.timing import Limits, stop_trajectory

CFG = config.load().motion
SELF_COLLIDING = np.array([0.0, 0.0, 0.0, -3.07, 0.0, 1.489, 0.785])  # wrist folded into the upper arm
IN_DESK = np.array([0.0, 1.6, 0.0, -0.3, 0.0, 1.9, 0.785])  # the TCP 1.5 cm below the desk top


@pytest.fixture(scope="module")
def planner() -> MotionPlanner:
    return MotionPlanner(CFG)


def grasp(xyz, yaw: float = 0.0) -> np.ndarray:
    """A top-down grasp pose (TCP z pointing down) at ``xyz``."""
    c, s = np.cos(yaw), np.sin(yaw)
    m = np.eye(4)
    m[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag([1.0, -1.0, -1.0])
    m[:3, 3] = xyz
    return m


def workspace_targets(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    b = config.load().bench
    return [grasp(rng.uniform(b.workspace_min, b.workspace_max), rng.uniform(-b.max_yaw, b.max_yaw)) for _ in range(n)]


def assert_within_limits(traj, limits: Limits, robot) -> None:
    tol = 1e-6
    assert np.all(traj.positions >= robot.lower - tol) and np.all(traj.positions <= robot.upper + tol)
    assert np.all(np.abs(traj.velocities) <= limits.velocity * (1 + 1e-3) + tol), "velocity limit exceeded"
    assert np.all(np.abs(traj.accelerations) <= limits.acceleration * (1 + 1e-3) + tol), "acceleration limit exceeded"
    # the samples' own finite differences agree with the reported velocities (no hidden jumps)
    fd = np.diff(traj.positions, axis=0) / np.diff(traj.times)[:, None]
    assert np.all(np.abs(fd) <= limits.velocity * 1.02 + tol)


def test_model_files_come_from_the_installed_package():
    files = panda_files()
    for path in (files.urdf, files.collision_urdf, files.srdf):
        assert path.is_file()
    assert "package://example-robot-data/robots/panda_description/meshes" in files.urdf.read_text()
    assert (files.share / "example-robot-data" / "robots").is_dir()


def test_home_tcp_matches_the_spec(planner):
    tcp = planner.robot.tcp(planner.robot.home)
    np.testing.assert_allclose(tcp[:3, 3], [0.307, 0.0, 0.487], atol=2e-3)
    assert tcp[2, 2] < -0.999  # the hand points down
    origins = planner.robot.joint_pose_origins(planner.robot.home)
    assert origins.shape == (len(JOINT_POSE_FRAMES), 3)
    np.testing.assert_allclose(origins[1], [0.0, 0.0, 0.333], atol=1e-6)


def test_self_and_desk_collisions_are_checked(planner):
    robot = planner.robot
    robot.set_keepout(None)
    assert not robot.touches(robot.home)
    assert robot.tcp(SELF_COLLIDING)[2, 3] > 0.1 and robot.touches(SELF_COLLIDING), "self-collision missed"
    assert robot.touches(IN_DESK), "desk collision missed"


def test_ik_reaches_targets_and_keeps_the_branch(planner):
    robot = planner.robot
    for target in workspace_targets(20, seed=1):
        q = robot.ik(target, robot.home)
        assert q is not None
        assert np.linalg.norm(robot.tcp(q)[:3, 3] - target[:3, 3]) < 1e-3
        moved = target.copy()
        moved[:3, 3] += [0.03, -0.02, 0.02]
        q2 = robot.ik(moved, q)
        assert q2 is not None and np.max(np.abs(q2 - q)) < 0.5, "a 4 cm replan flipped the arm to another branch"


@pytest.mark.parametrize("profile", ["thesis", "fast"])
def test_trajectories_stay_inside_the_limits_and_touch_nothing(planner, profile):
    mp = MotionPlanner(CFG, planner.robot, profile)
    rng = np.random.default_rng(3)
    for target in workspace_targets(6, seed=2):
        traj = mp.to_pose(planner.robot.home, np.zeros(7), target)
        assert_within_limits(traj, mp.limits, planner.robot)
        assert np.linalg.norm(planner.robot.tcp(traj.end)[:3, 3] - target[:3, 3]) < 1e-3
        assert planner.robot.sweep_touches(traj.positions, CFG.collision.recheck_step) is None
        # replan from a mid-trajectory state (moving) to a target moved 3-15 cm
        q, v = traj.sample(traj.duration * rng.uniform(0.2, 0.8))
        offset = rng.normal(size=3)
        moved = target.copy()
        moved[:3, 3] += offset / np.linalg.norm(offset) * rng.uniform(0.03, 0.15)
        moved[2, 3] = max(moved[2, 3], 0.08)
        replan = mp.to_pose(q, v, moved)
        np.testing.assert_allclose(replan.positions[0], q, atol=1e-9)
        np.testing.assert_allclose(replan.velocities[0], v, atol=1e-9)
        assert_within_limits(replan, mp.limits, planner.robot)
        assert planner.robot.sweep_touches(replan.positions, CFG.collision.recheck_step) is None


def tcp_speeds(robot, traj) -> np.ndarray:
    """The TCP's speed [m/s] at each sample, and between samples from its travel."""
    tcp = np.array([robot.tcp(q)[:3, 3] for q in traj.positions])
    travel = np.linalg.norm(np.diff(tcp, axis=0), axis=1) / np.diff(traj.times)
    sampled = [np.linalg.norm(robot.tcp_jacobian(q) @ v) for q, v in zip(traj.positions, traj.velocities, strict=True)]
    return np.concatenate((sampled, travel))


def test_a_tool_speed_limit_caps_the_tcp_speed_and_slows_only_what_it_must(planner):
    mp = MotionPlanner(CFG, planner.robot, "fast")
    limit = 0.25  # [m/s] ISO 10218-1's reduced speed
    for target in workspace_targets(6, seed=7):
        free = mp.to_pose(planner.robot.home, np.zeros(7), target)
        capped = mp.to_pose(planner.robot.home, np.zeros(7), target, tool_speed=limit)
        assert np.max(tcp_speeds(planner.robot, free)) > limit * 1.2  # the fast profile alone goes faster
        assert np.max(tcp_speeds(planner.robot, capped)) <= limit * 1.01
        assert_within_limits(capped, mp.limits, planner.robot)
        np.testing.assert_allclose(capped.end, free.end, atol=1e-9)  # the same path, only slower
        # a limit the motion never reaches changes nothing
        loose = mp.to_pose(planner.robot.home, np.zeros(7), target, tool_speed=100.0)
        assert loose.duration == pytest.approx(free.duration, rel=1e-6)
    with pytest.raises(PlanningError, match="stop"):
        mp.to_pose(planner.robot.home, np.zeros(7), target, tool_speed=0.0)


@pytest.mark.parametrize("profile", ["thesis", "fast"])
def test_stop_reaches_rest_within_half_a_second(planner, profile):
    limits = Limits.from_config(CFG, profile)
    rng = np.random.default_rng(4)
    for _ in range(20):
        v = limits.velocity * rng.uniform(-1, 1, 7)
        v[rng.integers(7)] = limits.velocity[1] * np.sign(rng.uniform(-1, 1))  # one joint at full speed
        stop = stop_trajectory(planner.robot.home, v, limits, CFG.timing)
        assert stop.duration <= 0.5
        np.testing.assert_array_equal(stop.velocities[-1], 0.0)
        assert np.all(np.abs(stop.accelerations) <= limits.acceleration * (1 + 1e-9))
        _, v_end = stop.sample(stop.duration)
        assert np.all(v_end == 0.0)


def test_unreachable_or_colliding_targets_are_refused(planner):
    home = planner.robot.home
    with pytest.raises(PlanningError, match="IK"):
        planner.to_pose(home, np.zeros(7), grasp([1.5, 0.0, 0.3]))  # beyond the arm's reach
    with pytest.raises(PlanningError, match="IK"):
        planner.to_pose(home, np.zeros(7), grasp([0.5, 0.0, -0.02]))  # inside the desk
    with pytest.raises(PlanningError, match="start"):
        planner.to_joints(SELF_COLLIDING, np.zeros(7), home)


def test_a_tilted_lateral_grasp_clears_the_keepout(planner):
    """Mark A of the N bags: the palm tilted 25 degrees, a long object, the grasp tilted with it.
    With the keep-out's top 4 cm below the target the open finger sat inside it and every plan
    failed (no collision-free IK) while the hand rested there; its top is at the object's centre
    now (collision.keepout_margin = the target's lift), which still guards the palm beneath."""
    from handover.perception.target import grasp_target

    perception = config.load().perception
    normal = np.array([-0.181, -0.382, 0.906])
    axis = np.array([-0.325, 0.893, 0.311])
    x = axis - (axis @ normal) * normal
    x /= np.linalg.norm(x)
    box = np.eye(4)
    box[:3, :3] = np.column_stack((x, np.cross(normal, x), normal))
    box[:3, 3] = [0.647, 0.194, 0.094]
    target = grasp_target(box, np.array([0.13, 0.019, 0.019]), perception.target)
    assert target is not None and target.lateral
    traj = planner.to_pose(planner.robot.home, np.zeros(7), target.pose)
    np.testing.assert_allclose(planner.robot.tcp(traj.end)[:3, 3], target.pose[:3, 3], atol=1e-3)
    assert planner.robot.tcp(traj.end)[2, 2] > -0.95, "the grasp was not tilted with the palm"


def test_a_grasp_half_a_turn_about_the_approach_is_reached_without_turning_the_wrist(planner):
    """A long object whose axis reads a few degrees the other side of the canonical one turns
    the target half a turn; the parallel gripper grasps it as well as it is: without the
    choice the wrist turned 3 rad, 12 s at the thesis's scaling."""
    mp = MotionPlanner(CFG, planner.robot, "thesis")
    target = grasp([0.74, 0.04, 0.15], yaw=1.5)
    q = planner.robot.ik(target, planner.robot.home)
    turned = target @ HALF_TURN
    traj = mp.to_pose(q, np.zeros(7), turned)
    assert np.max(np.abs(traj.end - q)) < 0.05
    assert traj.duration < 0.5
    np.testing.assert_allclose(planner.robot.tcp(traj.end)[:3, 3], target[:3, 3], atol=1e-3)
