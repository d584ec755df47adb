"""How panda_motion reaches the robot: :class:`RobotLink` sends the arm's commands and the hand's,
publishes the heartbeat and reports what the robot answers as events.

``motion.robot.interface`` chooses the robot:

- ``sim``: the simulated controller (sim_controller): JointTrajectory on ``motion.command_topic``,
  each finger's position as std_msgs/Float64 on ``motion.gripper.topic`` (a grasp: half the
  width the caller gives). Nothing is awaited but the fingers: a grasp holds the object once
  the joint states show them at its position (``fingers``), since the simulation has no object
  to stop them where franka_gripper would answer.
- ``franka``: franka_ros on a robot PC. The arm through the controller's follow_joint_trajectory
  action where its server answers (``arm`` auto or action), else (auto: not ``action_grace`` s after
  the topic's subscriber appeared) its command topic; an aborted
  or rejected goal is a log line and ``motion_failed``. The hand through franka_gripper's
  ``move`` (open) and ``grasp`` (closed: the width the caller gives, ``grasp_force``,
  ``epsilon_inner``/``epsilon_outer``), or its ``gripper_action`` (control_msgs/GripperCommand,
  whose position is one finger's opening); the grasp's result goes to ``on_grasp``. When the
  controller or the gripper has not answered ``server_timeout`` after start-up: one warning and
  ``robot_unavailable`` (the state machine stops), nothing is sent, and once both answer ``start``.

Every command, a stop included, takes the same path. The heartbeat (std_msgs/Header on
``handover/heartbeat`` at ``heartbeat_rate``) is what franka_guard on the robot PC watches: when it
stops, the guard brakes the arm.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import actionlib
import rospy
from actionlib_msgs.msg import GoalStatus
from control_msgs.msg import FollowJointTrajectoryAction, FollowJointTrajectoryGoal, GripperCommandAction
from control_msgs.msg import GripperCommandGoal as CommandGoal
from franka_gripper.msg import GraspAction, GraspEpsilon, GraspGoal, MoveAction, MoveGoal
from std_msgs.msg import Float64, Header
from trajectory_msgs.msg import JointTrajectory

from handover.config import MotionConfig
from handover.fsm import Event
from handover.ros import topics
from handover.ros.health import NodeHealth

STATUS = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}


class RobotLink:
    """The arm's and the hand's commands out, the robot's answers in as events (``on_event``)
    and grasp outcomes (``on_grasp``, True when the hand holds something)."""

    def __init__(
        self, m: MotionConfig, health: NodeHealth, on_event: Callable[[Event], None], on_grasp: Callable[[bool], None]
    ):
        """Publishers, timer and the robot's answers go through the node's ``health`` guard."""
        self.m, self.r, self.health = m, m.robot, health
        self.on_event, self.on_grasp = on_event, on_grasp
        self.franka = self.r.interface == "franka"
        if self.r.interface not in ("sim", "franka"):
            raise ValueError(f"motion.robot.interface {self.r.interface!r} is neither sim nor franka")
        self.command_pub = health.publisher(m.command_topic, JointTrajectory, queue_size=5)
        self.follow: actionlib.SimpleActionClient | None = None
        self.hands: dict[str, actionlib.SimpleActionClient] = {}
        self.width_pub: rospy.Publisher | None = None
        self._grasp_finger: float | None = None  # sim: where the fingers of the running grasp close to [m]
        if self.franka:
            if self.r.arm in ("auto", "action"):
                self.follow = actionlib.SimpleActionClient(topics.FRANKA_FOLLOW, FollowJointTrajectoryAction)
            if self.r.gripper == "franka_gripper":
                self.hands = {
                    "move": actionlib.SimpleActionClient(topics.FRANKA_MOVE, MoveAction),
                    "grasp": actionlib.SimpleActionClient(topics.FRANKA_GRASP, GraspAction),
                }
            elif self.r.gripper == "gripper_action":
                self.hands = {
                    "command": actionlib.SimpleActionClient(topics.FRANKA_GRIPPER_ACTION, GripperCommandAction)
                }
            else:
                raise ValueError(
                    f"motion.robot.gripper {self.r.gripper!r} is neither franka_gripper nor gripper_action"
                )
        else:
            self.width_pub = health.publisher(m.gripper.topic, Float64, queue_size=5, latch=True)
        self.use_action = False
        self._topic_since: float | None = None  # when the command topic's subscriber appeared
        self.ready = not self.franka
        self.heartbeat_pub = health.publisher(topics.HEARTBEAT, Header, queue_size=1)
        self.heartbeat = health.timer(1.0 / self.r.heartbeat_rate, self.beat)
        if self.franka:
            threading.Thread(target=health.guard(self.connect), daemon=True).start()

    # -- start-up ----------------------------------------------------------------------------
    def missing(self) -> list[str]:
        """What does not answer yet (the action servers, or the command topic's subscriber)."""
        out = []
        self.use_action = self.follow is not None and self.follow.wait_for_server(rospy.Duration(0.01))
        topic_up = self.command_pub.get_num_connections() > 0
        if topic_up and self._topic_since is None:
            self._topic_since = time.monotonic()
        if self.follow is not None and not self.use_action and topic_up:
            # franka's controller offers both at once; actionlib sees its server a status message later
            topic_up = time.monotonic() - self._topic_since >= self.r.action_grace
        if not self.use_action and (self.r.arm == "action" or not topic_up):
            where = (
                topics.FRANKA_FOLLOW if self.r.arm == "action" else f"{topics.FRANKA_FOLLOW} or {self.m.command_topic}"
            )
            out.append(f"the trajectory controller ({where})")
        for name, client in self.hands.items():
            if not client.wait_for_server(rospy.Duration(0.01)):
                out.append(f"the gripper's {name} action")
        return out

    def connect(self) -> None:
        """Wait for the robot; past ``server_timeout`` warn and tell robot_unavailable once, and
        ``start`` once it answers after all. Wall time: the robot runs on it."""
        deadline, told = time.monotonic() + self.r.server_timeout, False
        while not rospy.is_shutdown():
            missing = self.missing()
            if not missing:
                break
            if not told and time.monotonic() > deadline:
                rospy.logwarn(
                    "panda_motion: no answer from %s within %.1f s: is franka_control running on the robot PC, "
                    "with ROS_MASTER_URI and ROS_IP set on both machines? The arm will not move.",
                    " and ".join(missing),
                    self.r.server_timeout,
                )
                self.on_event(Event.ROBOT_UNAVAILABLE)
                told = True
            time.sleep(0.2)
        else:
            return
        path = topics.FRANKA_FOLLOW + " (action)" if self.use_action else self.m.command_topic + " (topic)"
        rospy.loginfo("panda_motion: the robot answers: arm through %s, gripper through %s", path, self.r.gripper)
        self.ready = True
        if told:
            self.on_event(Event.START)

    # -- commands ----------------------------------------------------------------------------
    def command(self, msg: JointTrajectory) -> None:
        """Send one trajectory (an empty one: the controller holds where the arm is)."""
        if not self._sendable("trajectory"):
            return
        if self.use_action:
            self.follow.send_goal(FollowJointTrajectoryGoal(trajectory=msg), done_cb=self.health.guard(self._arm_done))
        else:
            self.command_pub.publish(msg)

    def hand(self, finger: float, grasp_width: float | None) -> None:
        """Open to ``finger`` [m, each finger], or, with ``grasp_width`` [m, between the fingers],
        grasp what is that wide."""
        if not self._sendable("gripper command"):
            return
        if self.width_pub is not None:
            self._grasp_finger = None if grasp_width is None else 0.5 * grasp_width
            self.width_pub.publish(Float64(finger if grasp_width is None else self._grasp_finger))
            return
        r = self.r
        if "command" in self.hands:  # control_msgs/GripperCommand: one finger's opening; effort > 0 grasps
            goal = CommandGoal()
            goal.command.position = finger if grasp_width is None else 0.5 * grasp_width
            goal.command.max_effort = 0.0 if grasp_width is None else r.grasp_force
            done = self._move_done if grasp_width is None else self._command_done
            self.hands["command"].send_goal(goal, done_cb=self.health.guard(done))
        elif grasp_width is None:
            goal = MoveGoal(width=2.0 * finger, speed=r.grasp_speed)
            self.hands["move"].send_goal(goal, done_cb=self.health.guard(self._move_done))
        else:
            epsilon = GraspEpsilon(inner=r.epsilon_inner, outer=r.epsilon_outer)
            goal = GraspGoal(width=grasp_width, epsilon=epsilon, speed=r.grasp_speed, force=r.grasp_force)
            self.hands["grasp"].send_goal(goal, done_cb=self.health.guard(self._grasp_done))

    @property
    def awaits_fingers(self) -> bool:
        """sim: a grasp is running, so the fingers' joint states tell when it holds the object."""
        return self._grasp_finger is not None

    def fingers(self, position: float) -> bool:
        """sim: the fingers are at ``position`` [m, each]; True once, when that is the running
        grasp's (within ``motion.gripper.arrive_tolerance``): it holds the object now."""
        goal = self._grasp_finger
        if goal is None or abs(position - goal) > self.m.gripper.arrive_tolerance:
            return False
        self._grasp_finger = None
        return True

    def _sendable(self, what: str) -> bool:
        if not self.ready:
            self.health.warn(f"the robot does not answer: {what} not sent")
        return self.ready

    def beat(self, event: rospy.timer.TimerEvent) -> None:
        self.heartbeat_pub.publish(Header(stamp=rospy.Time.now()))

    # -- answers -----------------------------------------------------------------------------
    def _arm_done(self, status: int, result) -> None:
        if status in (GoalStatus.SUCCEEDED, GoalStatus.PREEMPTED, GoalStatus.RECALLED):
            return
        why = f"error {result.error_code} {result.error_string!r}" if result is not None else "no result"
        rospy.logwarn("panda_motion: the controller's goal ended %s: %s", STATUS.get(status, status), why)
        self.on_event(Event.MOTION_FAILED)

    def _move_done(self, status: int, result) -> None:
        if status != GoalStatus.SUCCEEDED or (result is not None and getattr(result, "success", True) is False):
            error = getattr(result, "error", "") if result is not None else ""
            rospy.logwarn("panda_motion: the gripper did not open (%s) %s", STATUS.get(status, status), error)

    def _grasp_done(self, status: int, result) -> None:
        held = status == GoalStatus.SUCCEEDED and result is not None and result.success
        if not held:
            error = result.error if result is not None else ""
            rospy.logwarn("panda_motion: the grasp failed (%s) %s", STATUS.get(status, status), error)
        self.on_grasp(held)

    def _command_done(self, status: int, result) -> None:
        held = status == GoalStatus.SUCCEEDED
        if not held:
            rospy.logwarn("panda_motion: the gripper_action grasp failed (%s)", STATUS.get(status, status))
        self.on_grasp(held)
