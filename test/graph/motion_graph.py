"""What the graph tests of panda_motion share: the recorded topics and the test's side of the FSM."""

import threading
import time
import unittest

import numpy as np
import rospy
import tf2_ros
from controller_verdicts import ControllerVerdicts
from geometry_msgs.msg import PoseStamped
from handover.msg import PoseStampedTyped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from handover.fsm import Event, State
from handover.geometry import quaternion_to_matrix
from handover.motion.robot import ARM_JOINTS, PandaRobot
from handover.ros.convert import matrix_to_pose, msg_to_trajectory
from handover.ros.params import load_config
from handover.safety.commands import CommandChecker


class MotionGraph(unittest.TestCase):
    """Records /joint_states, the commands, /event and /state; plays the rest of the graph
    (events to TRACKING, targets); waits for the fsm's IDLE before the first case."""

    @classmethod
    def setUpClass(cls):
        cls.cfg = load_config()
        cls.robot = PandaRobot(cls.cfg.motion)
        cls.checker = CommandChecker(cls.cfg, cls.robot.lower, cls.robot.upper)
        cls.lock = threading.RLock()
        cls.joint_states, cls.commands, cls.events, cls.states = [], [], [], []
        rospy.Subscriber("/joint_states", JointState, cls.keep(cls.joint_states, wall=True), queue_size=500)
        rospy.Subscriber(cls.cfg.motion.command_topic, JointTrajectory, cls.keep(cls.commands), queue_size=50)
        cls.controller = ControllerVerdicts(cls.cfg.motion.command_topic, cls.cfg.liveness.period)
        rospy.Subscriber("/event", String, cls.keep(cls.events), queue_size=100)
        rospy.Subscriber("/state", String, cls.keep(cls.states), queue_size=100)
        cls.event_pub = rospy.Publisher("/event", String, queue_size=10)
        cls.target_pub = rospy.Publisher("/pose_target_typed", PoseStampedTyped, queue_size=5)
        cls.tf = tf2_ros.Buffer()
        cls.listener = tf2_ros.TransformListener(cls.tf)
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and (
            cls.event_pub.get_num_connections() < 2 or cls.target_pub.get_num_connections() < 1
        ):
            time.sleep(0.1)
        assert cls.wait(lambda: cls.state() == State.IDLE, 30.0), f"fsm never reached IDLE: {cls.states}"

    @classmethod
    def keep(cls, into, wall=False):
        def callback(msg):
            with cls.lock:
                into.append((time.monotonic(), msg) if wall else (rospy.get_time(), msg))

        return callback

    @classmethod
    def wait(cls, predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with cls.lock:
                if predicate():
                    return True
            time.sleep(0.01)
        return False

    @classmethod
    def state(cls):
        return cls.states[-1][1].data if cls.states else None

    def event_since(self, event: Event, since: float, timeout: float) -> bool:
        return self.wait(lambda: any(t >= since and m.data == event for t, m in self.events), timeout)

    def commands_since(self, since: float) -> list[JointTrajectory]:
        with self.lock:
            return [m for t, m in self.commands if t >= since]

    def send(self, *events: Event):
        for event in events:
            self.event_pub.publish(String(event))
            time.sleep(0.05)

    def to_tracking(self):
        self.send(Event.HAND_SEEN, Event.OBJECT_SEEN)
        self.assertTrue(self.wait(lambda: self.state() == State.TRACKING, 5.0), f"no TRACKING: {self.state()}")
        time.sleep(0.1)  # panda_motion has the state too

    def target(self, xyz) -> np.ndarray:
        """A top-down panda_hand_tcp target at ``xyz`` in panda_link0, published; returns it (4x4)."""
        pose = np.eye(4)
        pose[:3, :3] = quaternion_to_matrix(self.cfg.perception.target.top_down)
        pose[:3, 3] = xyz
        stamped = PoseStamped(pose=matrix_to_pose(pose))
        stamped.header.stamp, stamped.header.frame_id = rospy.Time.now(), self.cfg.frames.base
        self.target_pub.publish(PoseStampedTyped(posestamped=stamped, lateral=False))
        return pose

    def check_limits(self, since: float) -> None:
        """Every command, in order: within the Panda's joint range and the profile's velocity
        and acceleration limits, continuous at its stamp's switch; and the controller refused
        none (one that came too late for its switch)."""
        with self.lock:
            commands = [m for t, m in self.commands if t >= since]
        for msg in commands:
            self.checker.check(msg_to_trajectory(msg, ARM_JOINTS), msg.header.stamp.to_sec())
        self.assertEqual(self.controller.refused(), {}, "commands the controller refused")
        self.assertEqual(self.checker.violations, [])
