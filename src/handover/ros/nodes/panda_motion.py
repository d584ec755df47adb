"""The ``panda_motion`` node: the stand-in for the thesis's MoveIt node (SPEC 2, 8).

Converts messages and calls the motion policy (handover.motion.policy): targets from
``pose_target_typed``, ``event`` and ``state`` in, ``event`` (motion_started, near_target,
target_reached, grasped, end, start, motion_failed, grasp_failed, clock_offset,
robot_unavailable) and the arm's and the hand's commands out, through the robot link
(handover.ros.robot_link: the simulated controller, or franka_ros's controller and gripper with
``motion.robot.interface`` franka, which also brings the heartbeat franka_guard watches). A grasp
is as wide as the last ``3d_object_bb`` measured across the fingers. Against franka_ros the joint
states' stamps are compared with the local clock on arrival (handover.motion.clock): an offset
beyond ``motion.robot.clock_tolerance`` is a throttled warning and ``clock_offset``. A timer at
``motion.tick_rate`` runs the distance checks and the watchdogs (joint states; ``3d_object_bb``
and colour frames while the arm moves toward the hand). On every colour frame it also publishes
``joint_poses``: the origins of the SPEC 6 links in the camera frame, for the joint state
interpolated at the frame's stamp, stamped with that frame's stamp (for the occlusion node).
Each trajectory sent also goes out, while someone listens, as the TCP path it takes
(``planned_path``, a latched visualization_msgs/Marker LINE_STRIP in panda_link0, for rviz).
The person's geometry (``person_geometry``, from the mediapipe node) is taken into panda_link0
for the policy's separation monitor (``safety.separation.enabled``), which tells
``protective_stop`` and ``protective_resume``; while someone listens, every tick also publishes
``separation_markers`` (a MarkerArray in panda_link0: the person's spheres, S_p around the arm's
point nearest them, the arm's links coloured by the monitor's zone).
With ``motion.clear_view.after_reach`` or ``when_held`` it keeps the hand's last ``2d_kps``
and, per frame, the camera they are seen by, for the policy's clear view. With the test-only
planner faults of ``faults`` switched on, the policy plans through a FlakyPlanner. The strategy's
replan_thr, the perception watchdog's timeouts, the speed profile's scaling and the clear view's
gain are tunable live (dynamic_reconfigure).
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Pose, PoseArray
from sensor_msgs.msg import CameraInfo, JointState
from std_msgs.msg import Header, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from handover.cfg import PandaMotionConfig
from handover.config import Config
from handover.faults import FlakyPlanner, wants_flaky_planner
from handover.fsm import Event, State, parse_event
from handover.geometry import extent_along
from handover.motion.actions import Actions
from handover.motion.clock import ClockOffset
from handover.motion.planner import MotionPlanner
from handover.motion.policy import make_policy, retune
from handover.motion.robot import ARM_JOINTS, FINGER_JOINTS
from handover.motion.timing import JointHistory
from handover.motion.waiting import HandView
from handover.msg import BoundingBox3DStamped, Keypoints2D, PersonGeometry, PoseStampedTyped
from handover.ros import topics, validate
from handover.ros.convert import (
    InputError,
    lookup_matrix,
    path_marker,
    pose_to_matrix,
    separation_markers,
    trajectory_to_msg,
    transform_to_matrix,
)
from handover.ros.entry import spin
from handover.ros.health import NodeHealth
from handover.ros.params import load_config
from handover.ros.robot_link import RobotLink
from handover.ros.tuning import Tuning

NAME = "panda_motion"


class PandaMotionNode:
    def __init__(self) -> None:
        self.cfg = load_config()
        m = self.cfg.motion
        self.warn_period = m.failure_period
        self.tf_timeout = rospy.Duration(m.tf_timeout)
        self.base, self.camera = self.cfg.frames.base, self.cfg.frames.camera
        self.lock = threading.Lock()
        planner = MotionPlanner(m)
        if wants_flaky_planner(self.cfg.faults):
            planner = FlakyPlanner(planner, self.cfg.faults)
        self.policy = make_policy(self.cfg, planner, clock=rospy.get_time)
        rospy.loginfo("panda_motion: strategy %s, profile %s", m.strategy, m.profile)
        self.history = JointHistory(m.joint_history, self.cfg.inputs.time_jump)
        self.tf = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.tf)
        self.health = health = NodeHealth(NAME, self.cfg.liveness)
        self.event_pub = health.publisher(topics.EVENT, String, queue_size=20)
        self.link = RobotLink(m, health, self.tell, self.on_grasp)
        self.clock = ClockOffset(m.robot.clock_tolerance, m.robot.clock_window) if self.link.franka else None
        self.box: BoundingBox3DStamped | None = None
        self.q: np.ndarray | None = None  # the last arm joint positions heard
        self.poses_pub = health.publisher(topics.JOINT_POSES, PoseArray, queue_size=10)
        self.path_pub = health.publisher(topics.PLANNED_PATH, Marker, queue_size=1, latch=True)
        self.separation_pub = health.publisher(topics.SEPARATION_MARKERS, MarkerArray, queue_size=1)
        # A callback's InputError is the guard's refusal of its topic (handover.ros.health).
        # tcp_nodelay: the commanded state and the watchdogs key on the joint states' arrival
        health.subscribe(topics.JOINT_STATES, JointState, self.on_joint_states, queue_size=20, tcp_nodelay=True)
        health.subscribe(topics.STATE, String, self.on_state, queue_size=20)
        health.subscribe(topics.EVENT, String, self.on_event, queue_size=50)
        health.subscribe(topics.TARGET_TYPED, PoseStampedTyped, self.on_target, queue_size=5)
        health.subscribe(topics.BOX, BoundingBox3DStamped, self.on_box, queue_size=5)
        health.subscribe(topics.PERSON, PersonGeometry, self.on_person, queue_size=5)
        # One /joint_poses per camera frame, keyed on the frame's camera_info: the same stamps as
        # the images, without deserialising an image (an image queue would drop frames under load,
        # and the occlusion node would then pass those frames through undrawn).
        health.subscribe(topics.DEPTH_INFO, CameraInfo, self.on_frame, queue_size=30)
        self.keypoints: np.ndarray | None = None
        if m.clear_view.after_reach or m.clear_view.when_held:
            health.subscribe(topics.KEYPOINTS, Keypoints2D, self.on_keypoints, queue_size=5)
        self.timer = health.timer(1.0 / m.tick_rate, self.on_tick)
        tunable = {
            "replan_thr": f"motion.{m.strategy}.replan_thr",
            "perception_timeout": "watchdog.perception_timeout",
            "frame_timeout": "watchdog.frame_timeout",
            "velocity_scaling": f"motion.profiles.{m.profile}.velocity_scaling",
            "acceleration_scaling": f"motion.profiles.{m.profile}.acceleration_scaling",
            "clear_view_min_gain": "motion.clear_view.min_gain",
        }
        self.tuning = Tuning(PandaMotionConfig, self.cfg, tunable, self.retune, self.lock)

    def retune(self, cfg: Config) -> None:
        """The policy takes the retuned thresholds (called under the lock)."""
        self.cfg = cfg
        retune(self.policy, cfg)

    # -- inputs ----------------------------------------------------------------------------
    def on_joint_states(self, msg: JointState) -> None:
        now = rospy.get_time()
        stamp = validate.stamp(msg.header, now, self.cfg.inputs)
        state = validate.joint_state(msg, ARM_JOINTS, self.cfg.motion.velocity_limits, self.cfg.inputs)
        if state is None:
            return  # another device's joints (e.g. the gripper alone)
        fingers = None
        if self.link.awaits_fingers:
            speeds = (self.cfg.motion.gripper.speed,) * len(FINGER_JOINTS)
            fingers = validate.joint_state(msg, FINGER_JOINTS, speeds, self.cfg.inputs)
        with self.lock:
            # measured when, on this clock: the robot's stamp plus its clock's offset (franka_ros)
            measured = stamp + (self.clock.offset if self.clock is not None else 0.0)
            self.policy.on_joint_state(*state, now, measured)
            self.q = state[0]
            note = self.history.add(stamp or now, state[0], now)
            held = fingers is not None and self.link.fingers(float(fingers[0][0]))
        if note is not None:
            self.health.warn(note)
        if held:
            self.on_grasp(True)
        if self.clock is not None and stamp:
            self.check_clock(stamp, now)

    def check_clock(self, stamp: float, now: float) -> None:
        change = self.clock.add(stamp, now)
        if change is False:
            rospy.loginfo("panda_motion: the robot's clock is back within the tolerance: %s", self.clock.describe())
        elif self.clock.beyond:
            self.health.warn(
                f"{self.clock.describe()}: commands start at the wrong time; synchronise the clocks (chrony)"
            )
        if change is True:
            self.tell(Event.CLOCK_OFFSET)

    def on_state(self, msg: String) -> None:
        try:
            state = State(msg.data.strip())
        except ValueError:
            raise InputError(f"unknown state {msg.data[:40]!r}") from None
        with self.lock:
            self.policy.on_state(state)

    def on_event(self, msg: String) -> None:
        event = parse_event(msg.data)
        if event is None:
            return
        with self.lock:
            now = rospy.get_time()
            self.apply(self.policy.on_event(event, now), now)

    def on_target(self, msg: PoseStampedTyped) -> None:
        stamped = msg.posestamped
        frame = validate.frame_id(stamped.header.frame_id)
        target = validate.pose(stamped.pose, self.cfg.inputs)
        if frame != self.base:
            target = lookup_matrix(self.tf, self.base, frame, stamped.header.stamp, self.tf_timeout) @ target
        with self.lock:
            now = rospy.get_time()
            self.apply(self.policy.on_target(target, now), now)

    def on_box(self, msg: BoundingBox3DStamped) -> None:
        validate.box(msg, self.cfg.inputs)  # a malformed box is no sign of live perception
        self.box = msg
        with self.lock:
            self.policy.on_perception(rospy.get_time())

    def on_person(self, msg: PersonGeometry) -> None:
        validate.stamp(msg.header, rospy.get_time(), self.cfg.inputs)
        person = validate.person(msg, self.cfg.inputs)
        if person.frame != self.base:
            to_base = lookup_matrix(self.tf, self.base, person.frame, msg.header.stamp, self.tf_timeout)
            person = person.transformed(to_base, self.base)
        with self.lock:
            self.policy.on_person(person)

    def on_tick(self, event: rospy.timer.TimerEvent) -> None:
        with self.lock:
            now = rospy.get_time()
            self.apply(self.policy.on_tick(now), now)
            if self.separation_pub.get_num_connections():
                self.publish_separation(now)

    def publish_separation(self, now: float) -> None:
        """The separation monitor's view for rviz (called under the lock)."""
        guard = self.policy.separation
        if guard.monitor is None or self.policy.arm.measured is None:
            return
        q = self.policy.arm.current(now)[0]
        zone = "free" if guard.verdict is None else str(guard.verdict.zone)
        starts, ends = guard.monitor.arm.segments(q)
        along = np.linspace(0.0, 1.0, 4)[None, :, None]  # each capsule as 4 spheres along its axis
        centres = (starts[:, None] + along * (ends - starts)[:, None]).reshape(-1, 3)
        arm = (centres, np.repeat(guard.monitor.arm.radii, 4))
        header = Header(stamp=rospy.Time.from_sec(now), frame_id=self.base)
        self.separation_pub.publish(separation_markers(header, guard.person, zone, arm, guard.shell(q)))

    def on_keypoints(self, msg: Keypoints2D) -> None:
        self.keypoints = validate.keypoints(msg.x, msg.y)

    def on_frame(self, msg: CameraInfo) -> None:
        intr = validate.camera_info(msg, self.cfg.inputs)
        stamp = msg.header.stamp
        with self.lock:
            self.policy.on_frame(rospy.get_time())
            q = self.history.at(stamp.to_sec(), self.cfg.motion.joint_state_timeout)
            origins = None if q is None else self.policy.robot.joint_pose_origins(q)
        if origins is None:
            raise InputError("no joint state at the frame's stamp")
        try:
            tf = self.tf.lookup_transform(self.camera, self.base, rospy.Time(0), self.tf_timeout)
        except tf2_ros.TransformException as err:
            raise InputError(f"no {self.camera} transform: {err}") from err
        camera_from_base = transform_to_matrix(tf.transform)
        if self.keypoints is not None:
            view = HandView(self.keypoints, intr, np.linalg.inv(camera_from_base))
            with self.lock:
                self.policy.on_view(view)
        out = PoseArray()
        out.header.stamp, out.header.frame_id = stamp, self.camera
        for p in origins @ camera_from_base[:3, :3].T + camera_from_base[:3, 3]:
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = (float(c) for c in p)
            pose.orientation.w = 1.0
            out.poses.append(pose)
        self.poses_pub.publish(out)

    def on_grasp(self, held: bool) -> None:
        """The gripper's answer to a grasp (franka_ros): True when it holds something."""
        with self.lock:
            now = rospy.get_time()
            self.apply(self.policy.on_grasp_result(held, now), now)

    # -- outputs ---------------------------------------------------------------------------
    def tell(self, event: Event) -> None:
        self.event_pub.publish(String(str(event)))

    def grasp_width(self) -> float:
        """The last box's extent along the line the fingers close on [m], or the closed width
        when no box is known."""
        box, q = self.box, self.q
        fallback = 2.0 * self.cfg.motion.gripper.closed_width
        if box is None or q is None:
            self.health.warn("no box to size the grasp: closing fully")
            return fallback
        frame = box.header.frame_id.lstrip("/") or self.base
        try:
            tf = self.tf.lookup_transform(self.base, frame, rospy.Time(0), self.tf_timeout)
        except tf2_ros.TransformException as err:
            self.health.warn(f"box frame not usable ({err}): closing fully")
            return fallback
        rotation = transform_to_matrix(tf.transform)[:3, :3] @ pose_to_matrix(box.center)[:3, :3]
        size = (box.size.x, box.size.y, box.size.z)
        fingers = self.policy.robot.tcp(q)[:3, 1]  # panda_hand's fingers move along its y axis
        return min(extent_along(rotation, size, fingers), 2.0 * self.cfg.motion.gripper.open_width)

    def apply(self, actions: Actions, now: float) -> None:
        stamp = rospy.Time.from_sec(now)
        for text in actions.warnings:
            rospy.logwarn_throttle_identical(self.warn_period, "panda_motion: " + text)
        if actions.stop:  # the last resort, when no braking trajectory can be planned
            stop = JointTrajectory(joint_names=list(ARM_JOINTS))
            stop.header.stamp = stamp
            self.link.command(stop)
        if actions.trajectory is not None:
            late = rospy.get_time() - actions.start
            if late > 0:  # the controller splices it in on arrival, where the running command has moved on
                rospy.logwarn_throttle(
                    self.warn_period,
                    "panda_motion: a command went out %.3f s after its start: "
                    "the planner is slower than motion.timing.lead_margin allows for",
                    late,
                )
            msg = trajectory_to_msg(actions.trajectory, ARM_JOINTS, rospy.Time.from_sec(actions.start))
            self.link.command(msg)
            if self.path_pub.get_num_connections():
                tcp = [self.policy.robot.tcp(q)[:3, 3].copy() for q in actions.trajectory.positions]
                self.path_pub.publish(path_marker(Header(stamp=stamp, frame_id=self.base), np.array(tcp)))
        if actions.gripper is not None:
            closing = actions.gripper < self.cfg.motion.gripper.open_width
            self.link.hand(actions.gripper, self.grasp_width() if closing else None)
        for event in actions.events:
            self.tell(event)


def main() -> None:
    rospy.init_node(NAME)
    PandaMotionNode()
    spin()
