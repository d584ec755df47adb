"""The ``pose_planner`` node: 3d_object_bb + state -> pose_target, pose_target_typed and
object_seen / object_lost / hand_moved / target_unreachable on event (SPEC 2, 4, 5; thesis
Algorithm 2). The box goes to panda_link0 through tf2 (static transforms from the bag or the
launch); a target outside the arm's workspace is not published, with one throttled line. With
``perception/estimator/predict`` a timer also publishes predicted targets through perception
gaps. ``reactive_thr`` and ``object_seen_score`` are tunable live (dynamic_reconfigure)."""

from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped

from handover.cfg import PosePlannerConfig
from handover.config import PerceptionConfig
from handover.fsm import Event
from handover.msg import BoundingBox3DStamped, PoseStampedTyped
from handover.perception.target import PosePlanner, Target
from handover.ros import topics, validate
from handover.ros.convert import lookup_matrix, matrix_to_pose
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.perception_io import EventPublisher, StateListener
from handover.ros.tuning import Tuning

NAME = "pose_planner"
TUNABLE = {"reactive_thr": "target.reactive_thr", "object_seen_score": "target.object_seen_score"}


class PosePlannerNode:
    def __init__(self) -> None:
        config = load_config()
        self.inputs = config.inputs
        self.health = health = NodeHealth(NAME, config.liveness)
        self.base = config.frames.base
        self.tf_timeout = rospy.Duration(config.perception.target.tf_timeout)
        self.planner = PosePlanner.from_config(config.perception, config.motion.collision.desk_top)
        self.lock = threading.Lock()  # the box callback and the gap timer share the planner
        self.state = StateListener(health, self.planner.state_changed)
        self.send = EventPublisher(health)
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.target_pub = health.publisher(topics.TARGET, PoseStamped, queue_size=1)
        self.typed_pub = health.publisher(topics.TARGET_TYPED, PoseStampedTyped, queue_size=1)
        health.subscribe(topics.BOX, BoundingBox3DStamped, self.on_box, queue_size=1)
        if self.planner.estimator is not None:
            self.timer = health.timer(config.perception.estimator.period, self.on_gap)
        self.tuning = Tuning(PosePlannerConfig, config.perception, TUNABLE, self.retune, self.lock)

    def retune(self, perception: PerceptionConfig) -> None:
        """The planner takes the retuned thresholds from its next box on (called under the lock)."""
        self.planner.cfg = perception.target

    def on_box(self, msg: BoundingBox3DStamped) -> None:
        validate.stamp(msg.header, rospy.get_time(), self.inputs)
        frame, centre, size, score = validate.box(msg, self.inputs)  # an InputError: the guard's refusal
        box_pose = None
        if np.all(size > 0):
            box_pose = lookup_matrix(self.buffer, self.base, frame, msg.header.stamp, self.tf_timeout) @ centre
        with self.lock:
            stamp, now = msg.header.stamp.to_sec(), rospy.get_time()
            out = self.planner.on_box(self.state.state, box_pose, size, score, stamp, now)
            self.warn_unreachable()
        self.publish(*out, msg.header.stamp)

    def on_gap(self, _: rospy.timer.TimerEvent) -> None:
        now = rospy.Time.now()
        with self.lock:
            out = self.planner.on_tick(self.state.state, now.to_sec())
            self.warn_unreachable()
        self.publish(*out, now)

    def warn_unreachable(self) -> None:
        if self.planner.unreachable is not None:
            self.health.warn(f"no target: the object is {self.planner.unreachable}")

    def publish(self, events: list[Event], target: Target | None, stamp: rospy.Time) -> None:
        for event in events:
            self.send(event)
        if target is None:
            return
        pose = PoseStamped(pose=matrix_to_pose(target.pose))
        pose.header.stamp, pose.header.frame_id = stamp, self.base
        self.target_pub.publish(pose)
        self.typed_pub.publish(PoseStampedTyped(posestamped=pose, lateral=target.lateral))


def main() -> None:
    rospy.init_node(NAME)
    PosePlannerNode()
    spin()
