"""The ``sim_controller`` node: the simulated joint_trajectory_controller (SPEC 8).

Subscribes the JointTrajectory command topic (``motion.command_topic``) and the gripper's
width command, publishes ``joint_states`` (arm and both fingers) from a rospy.Timer at
``motion.sim.rate``. A command a real Panda would reject, or a width that is not finite, is
refused (SimulatedController): one throttled log line per kind of reason, counted on the
node's liveness under the command topic. Time is rospy time, so it follows /clock when a
bag plays with --clock. The lab's robot PC, interfaces and rates as franka_ros has them, is
the fake_robot_pc node.
"""

from __future__ import annotations

import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from handover.motion.controller import SimulatedController
from handover.motion.robot import ARM_JOINTS, FINGER_JOINTS, PandaRobot
from handover.ros import topics
from handover.ros.convert import msg_to_trajectory
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config

NAME = "sim_controller"


class SimControllerNode:
    def __init__(self) -> None:
        config = load_config()
        cfg = config.motion
        robot = PandaRobot(cfg)
        self.controller = SimulatedController(cfg, robot.lower, robot.upper)
        self.time_jump = config.inputs.time_jump
        self.health = health = NodeHealth(NAME, config.liveness)
        self.pub = health.publisher(topics.JOINT_STATES, JointState, queue_size=10)
        self.command_topic, self.gripper_topic = cfg.command_topic, cfg.gripper.topic
        # tcp_nodelay: a command is spliced in at its stamp, so nothing may hold it back in TCP
        health.subscribe(cfg.command_topic, JointTrajectory, self.on_command, queue_size=5, tcp_nodelay=True)
        health.subscribe(cfg.gripper.topic, Float64, self.on_gripper, queue_size=5)
        self.last_stamp = 0.0
        self.timer = health.timer(1.0 / cfg.sim.rate, self.on_timer)

    def on_command(self, msg: JointTrajectory) -> None:
        now = rospy.get_time()
        try:
            traj = msg_to_trajectory(msg, ARM_JOINTS)
        except ValueError as err:
            self.controller.command(None, now, now)
            self.health.refuse(self.command_topic, f"bad trajectory, stopping: {err}")
            return
        start = msg.header.stamp.to_sec() or now
        refused = self.controller.command(traj, start, now)
        if refused:
            self.health.refuse(self.command_topic, f"{refused}; stopping")

    def on_gripper(self, msg: Float64) -> None:
        refused = self.controller.grip(msg.data, rospy.get_time())
        if refused:
            self.health.refuse(self.gripper_topic, refused)

    def on_timer(self, event: rospy.timer.TimerEvent) -> None:
        # Under /use_sim_time the clock moves in /clock steps (the launch plays at 250 Hz): a tick
        # that sees no new time publishes nothing, since tf drops a repeated stamp anyway.
        now = rospy.get_time()
        if now < self.last_stamp - self.time_jump:  # time went back (a bag restarted): carry on from now
            self.health.warn(f"the clock went back {self.last_stamp - now:.3f} s")
            self.last_stamp = 0.0
        if now <= self.last_stamp:
            return
        self.last_stamp = now
        q, v = self.controller.state(now)
        finger = self.controller.finger(now)
        msg = JointState()
        msg.header.stamp = rospy.Time.from_sec(now)
        msg.name = list(ARM_JOINTS + FINGER_JOINTS)
        msg.position = [*q.tolist(), finger, finger]
        msg.velocity = [*v.tolist(), 0.0, 0.0]
        try:
            self.pub.publish(msg)
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise  # only a tick racing the shutdown (publisher already closed) is expected


def main() -> None:
    rospy.init_node(NAME)
    SimControllerNode()
    spin()
