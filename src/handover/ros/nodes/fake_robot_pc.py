"""fake_robot_pc node: the robot PC as franka_ros presents it, without a robot.

It offers exactly what franka_control.launch with the position_joint_trajectory_controller
and franka_gripper_node offer, with their semantics and rates (``robot_pc`` in the config):

- ``/position_joint_trajectory_controller/command`` (trajectory_msgs/JointTrajectory) and
  ``.../follow_joint_trajectory`` (control_msgs/FollowJointTrajectoryAction): a new trajectory
  replaces the running one (a goal preempts the active goal, which is canceled), an empty one
  holds the measured position at once, and a goal succeeds once its end is reached within
  ``goal_tolerance`` (aborted with GOAL_TOLERANCE_VIOLATED ``goal_time`` after its end
  otherwise; INVALID_JOINTS or INVALID_GOAL rejections as joint_trajectory_controller gives
  them). A command a real Panda would reject (SimulatedController) is refused with a log line,
  and the arm holds.
- ``/franka_state_controller/joint_states`` (the arm), ``/franka_gripper/joint_states`` (the
  fingers, each half the width) and ``/joint_states`` (the latest of both, merged as
  joint_state_publisher does), each at its rate.
- ``/franka_gripper/{move,grasp,homing,stop}`` (franka_gripper actions) and
  ``/franka_gripper/gripper_action`` (control_msgs/GripperCommandAction), as SimulatedHand
  models them. The private parameter ``~object`` is what lies between the fingers: its width
  [m], or ``nothing`` (read at each command, so a test can change it between grasps).

Time is rospy time; the fake, like franka_control, is meant to run on wall time.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import actionlib
import numpy as np
import rospy
from control_msgs.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryFeedback,
    FollowJointTrajectoryResult,
    GripperCommandAction,
    GripperCommandResult,
)
from franka_gripper.msg import (
    GraspAction,
    GraspResult,
    HomingAction,
    HomingResult,
    MoveAction,
    MoveResult,
    StopAction,
    StopResult,
)
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from handover.motion.controller import SimulatedController
from handover.motion.gripper import SimulatedHand
from handover.motion.robot import ARM_JOINTS, FINGER_JOINTS, PandaRobot
from handover.ros import topics
from handover.ros.convert import msg_to_trajectory
from handover.ros.entry import spin
from handover.ros.params import load_config

NAME = "fake_robot_pc"
Result = FollowJointTrajectoryResult


class ActiveGoal:
    """The follow_joint_trajectory goal the arm executes, with its end and tolerances."""

    def __init__(self, gh, end: float, q_end: np.ndarray, tolerance: np.ndarray, goal_time: float):
        self.gh, self.end, self.q_end, self.tolerance, self.goal_time = gh, end, q_end, tolerance, goal_time


class FakeRobotPcNode:
    def __init__(self):
        cfg = load_config("~config")
        self.cfg, self.pc = cfg.motion, cfg.robot_pc
        robot = PandaRobot(cfg.motion)
        self.arm = SimulatedController(cfg.motion, robot.lower, robot.upper, mode="franka")
        self.hand = SimulatedHand(cfg.robot_pc.hand, cfg.robot_pc.hand.max_width)
        self.lock = threading.RLock()
        self.active: ActiveGoal | None = None
        self.warn_period = cfg.motion.failure_period
        self.last_arm: JointState | None = None
        self.last_fingers: JointState | None = None

        self.arm_pub = rospy.Publisher(topics.FRANKA_ARM_STATES, JointState, queue_size=10)
        self.finger_pub = rospy.Publisher(topics.FRANKA_FINGER_STATES, JointState, queue_size=1)
        self.merged_pub = rospy.Publisher(topics.JOINT_STATES, JointState, queue_size=10)
        rospy.Subscriber(topics.FRANKA_COMMAND, JointTrajectory, self.on_command, queue_size=1)
        self.follow = actionlib.ActionServer(
            topics.FRANKA_FOLLOW, FollowJointTrajectoryAction, self.on_goal, self.on_cancel, False
        )
        self.servers = [
            self._gripper_server(topics.FRANKA_MOVE, MoveAction, MoveResult, self._move),
            self._gripper_server(topics.FRANKA_GRASP, GraspAction, GraspResult, self._grasp),
            self._gripper_server(topics.FRANKA_HOMING, HomingAction, HomingResult, self._homing),
        ]
        self.stop_server = actionlib.SimpleActionServer(topics.FRANKA_STOP, StopAction, self.on_stop, False)
        self.command_server = actionlib.SimpleActionServer(
            topics.FRANKA_GRIPPER_ACTION, GripperCommandAction, self.on_gripper_action, False
        )
        self.servers += [self.stop_server, self.command_server]
        self.follow.start()
        for server in self.servers:
            server.start()
        self.timers = [
            rospy.Timer(rospy.Duration(1.0 / self.pc.arm_rate), self.publish_arm),
            rospy.Timer(rospy.Duration(1.0 / self.pc.gripper_rate), self.publish_fingers),
            rospy.Timer(rospy.Duration(1.0 / self.pc.merged_rate), self.publish_merged),
            rospy.Timer(rospy.Duration(1.0 / self.pc.monitor_rate), self.monitor),
        ]

    # -- the arm: command topic and follow_joint_trajectory ---------------------------------
    def _splice(self, msg: JointTrajectory, now: float) -> str | None:
        """The controller takes ``msg`` (empty: hold), or says why it refused it (then holds)."""
        try:
            points = msg_to_trajectory(msg, ARM_JOINTS, from_zero=False)
        except ValueError as err:
            self.arm.command(None, now, now)
            return f"trajectory refused: {err}"
        if points is None:
            self.arm.command(None, now, now)
            return None
        stamp = msg.header.stamp.to_sec()
        return self.arm.follow(points, stamp or now, now, stamped=stamp > 0.0)

    def _preempt(self) -> None:
        if self.active is not None:
            self.active.gh.set_canceled()
            self.active = None

    def on_command(self, msg: JointTrajectory) -> None:
        with self.lock:
            refused = self._splice(msg, rospy.get_time())
            self._preempt()
        if refused:
            rospy.logwarn_throttle(self.warn_period, "fake_robot_pc: %s; holding", refused)

    def on_goal(self, gh) -> None:
        goal = gh.get_goal()
        names = list(goal.trajectory.joint_names)
        if len(names) != len(ARM_JOINTS) or set(names) != set(ARM_JOINTS):
            rospy.logerr("fake_robot_pc: joints on incoming goal don't match the controller joints")
            gh.set_rejected(Result(error_code=Result.INVALID_JOINTS))
            return
        with self.lock:
            now = rospy.get_time()
            refused = self._splice(goal.trajectory, now)
            if refused:
                self._preempt()
                rospy.logwarn_throttle(self.warn_period, "fake_robot_pc: goal %s; holding", refused)
                gh.set_rejected(Result(error_code=Result.INVALID_GOAL, error_string=refused))
                return
            self._preempt()
            gh.set_accepted()
            end = self.arm.end_time()
            self.active = ActiveGoal(gh, end, self.arm.state(end)[0], *self._tolerances(goal))

    def _tolerances(self, goal) -> tuple[np.ndarray, float]:
        """Per-joint goal tolerance [rad] and goal time [s]: the goal's where it sets them (> 0;
        -1 erases a tolerance), the controller's defaults otherwise."""
        tolerance = np.full(len(ARM_JOINTS), self.pc.goal_tolerance)
        for item in goal.goal_tolerance:
            if item.name in ARM_JOINTS and item.position != 0.0:
                tolerance[ARM_JOINTS.index(item.name)] = np.inf if item.position < 0 else item.position
        goal_time = goal.goal_time_tolerance.to_sec()
        return tolerance, goal_time if goal_time > 0.0 else self.pc.goal_time

    def on_cancel(self, gh) -> None:
        with self.lock:
            if self.active is not None and self.active.gh == gh:
                now = rospy.get_time()
                self.arm.command(None, now, now)
                self.active = None
                gh.set_canceled()

    def monitor(self, event: rospy.timer.TimerEvent) -> None:
        with self.lock:
            goal = self.active
            if goal is None:
                return
            now = rospy.get_time()
            q, v = self.arm.state(now)
            if now < goal.end:
                feedback = FollowJointTrajectoryFeedback(joint_names=list(ARM_JOINTS))
                feedback.header.stamp = rospy.Time.from_sec(now)
                feedback.desired = feedback.actual = JointTrajectoryPoint(positions=q.tolist(), velocities=v.tolist())
                feedback.error = JointTrajectoryPoint(positions=[0.0] * len(q), velocities=[0.0] * len(q))
                goal.gh.publish_feedback(feedback)
                return
            error = np.abs(q - goal.q_end)
            if np.all(error <= goal.tolerance):
                goal.gh.set_succeeded(Result(error_code=Result.SUCCESSFUL))
                self.active = None
            elif now > goal.end + goal.goal_time:
                i = int(np.argmax(error - goal.tolerance))
                text = f"{ARM_JOINTS[i]} goal error {error[i]:.6f}"
                goal.gh.set_aborted(Result(error_code=Result.GOAL_TOLERANCE_VIOLATED, error_string=text))
                self.active = None

    # -- joint states --------------------------------------------------------------------
    def _publish(self, pub: rospy.Publisher, msg: JointState) -> None:
        try:
            pub.publish(msg)
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise  # only a tick racing the shutdown (publisher already closed) is expected

    def publish_arm(self, event: rospy.timer.TimerEvent) -> None:
        now = rospy.get_time()
        with self.lock:
            q, v = self.arm.state(now)
        msg = JointState(name=list(ARM_JOINTS), position=q.tolist(), velocity=v.tolist(), effort=[0.0] * len(q))
        msg.header.stamp = rospy.Time.from_sec(now)
        self.last_arm = msg
        self._publish(self.arm_pub, msg)

    def publish_fingers(self, event: rospy.timer.TimerEvent) -> None:
        now = rospy.get_time()
        with self.lock:
            finger = 0.5 * self.hand.width(now)
        msg = JointState(name=list(FINGER_JOINTS), position=[finger, finger], velocity=[0.0] * 2, effort=[0.0] * 2)
        msg.header.stamp = rospy.Time.from_sec(now)
        self.last_fingers = msg
        self._publish(self.finger_pub, msg)

    def publish_merged(self, event: rospy.timer.TimerEvent) -> None:
        arm, fingers = self.last_arm, self.last_fingers
        if arm is None or fingers is None:
            return
        msg = JointState(
            name=arm.name + fingers.name,
            position=list(arm.position) + list(fingers.position),
            velocity=list(arm.velocity) + list(fingers.velocity),
            effort=list(arm.effort) + list(fingers.effort),
        )
        msg.header.stamp = rospy.Time.now()
        self._publish(self.merged_pub, msg)

    # -- the gripper -------------------------------------------------------------------
    def _object(self) -> float | None:
        value = rospy.get_param("~object", "nothing")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if value != "nothing":
            rospy.logwarn_throttle(self.warn_period, "fake_robot_pc: ~object %r: neither a width nor 'nothing'", value)
        return None

    def _move(self, goal, now: float) -> int | str:
        return self.hand.move(goal.width, goal.speed, now, self._object())

    def _homing(self, goal, now: float) -> int:
        return self.hand.homing(now)

    def _grasp(self, goal, now: float) -> int | str:
        e = goal.epsilon
        return self.hand.grasp(goal.width, goal.speed, goal.force, e.inner, e.outer, now, self._object())

    def _wait(self, serial: int) -> str | bool:
        """Block (as libfranka does) until command ``serial`` is over; its outcome."""
        period = self.pc.hand.poll_period
        while not rospy.is_shutdown():
            with self.lock:
                if not self.hand.running(serial, rospy.get_time()):
                    return self.hand.outcome(serial)
            rospy.sleep(period)
        return "command aborted"

    def _gripper_server(self, name: str, action, result_cls, start: Callable) -> actionlib.SimpleActionServer:
        """A franka_gripper action: succeeded with the command's success, aborted with the
        error when libfranka would throw (a failed or aborted command)."""
        server: actionlib.SimpleActionServer

        def execute(goal) -> None:
            with self.lock:
                serial = start(goal, rospy.get_time())
            outcome = serial if isinstance(serial, str) else self._wait(serial)
            if isinstance(outcome, str):
                rospy.logerr("fake_robot_pc: %s: %s", name, outcome)
                server.set_aborted(result_cls(success=False, error=outcome))
            else:
                server.set_succeeded(result_cls(success=outcome))

        server = actionlib.SimpleActionServer(name, action, execute, False)
        return server

    def on_stop(self, goal) -> None:
        with self.lock:
            self.hand.stop(rospy.get_time())
        self.stop_server.set_succeeded(StopResult(success=True))

    def on_gripper_action(self, goal) -> None:
        server, command = self.command_server, goal.command
        with self.lock:
            started = self.hand.gripper_command(command.position, command.max_effort, rospy.get_time(), self._object())
        outcome = started if isinstance(started, (str, bool)) else self._wait(started)
        if outcome is True:
            with self.lock:
                width = self.hand.width(rospy.get_time())
            server.set_succeeded(GripperCommandResult(position=width, effort=0.0, stalled=False, reached_goal=True))
            return
        if isinstance(outcome, str):
            rospy.logerr("fake_robot_pc: gripper_action %s", outcome)
        server.set_aborted()


def main() -> None:
    rospy.init_node(NAME)
    FakeRobotPcNode()
    spin()
