"""The motion policy: what the motion node does with targets, events and joint states (thesis
Algorithms 3-4, 8-13), composed of parts with one job each.

The node only converts messages; everything it decides is here, with time passed in as a number
so that a test can play a whole handover without ROS. Every call returns
:class:`~handover.motion.actions.Actions`. :class:`MotionPolicy` sequences the parts:

- the strategy (:mod:`handover.motion.strategies`) decides what a target or a retreat request does;
- the arm commander (:mod:`handover.motion.commander`) plans from the commanded state and sends;
- the watchdogs (:mod:`handover.motion.watchdogs`): stale joint states stop the arm with a braking
  trajectory from the commanded state (the controller's empty-trajectory stop, a hard stop on
  franka_ros, only when nothing commanded is known), and once they are back the arm carries on
  with what it was doing (to the target, home), planned from what they say. Stale perception or
  camera frames stop an arm moving toward the hand with a braking trajectory within the limits,
  tell ``perception_stale`` and hold it; once input is fresh again the arm resumes toward its target.
  Joints farther than ``follow_tolerance`` from the commanded state mean the controller does not
  play the command (it refused it and stopped): the command is forgotten and the arm carries on
  as after lost joint states, planned from what they say;
- the grasp sequence (:mod:`handover.motion.grasp`): target_reached -> stop, close the hand, wait
  for the gripper's answer (at most ``close_time``), ``grasped``, go home, ``end`` (a grasp the gripper reports empty:
  ``grasp_failed``, home, no ``grasped``, no ``end``); until ``grasped`` the reactive strategy
  may give it up (:meth:`MotionPolicy.yield_to`), and a TRACKING heard while closing opens the
  hand (the next target replans). In keep_reaching target_reached does not grasp: the arm waits
  ``hover`` above each target, open fingers clear of the palm, and the next target (TRACKING
  again) moves it on;
- the clear view (:mod:`handover.motion.clear_view`): where a waiting arm stands so the camera
  sees the hand;
- the separation guard (:mod:`handover.motion.separation`): every tick the separation monitor
  judges the commanded joint state against the person's latest geometry. A protective stop
  brakes a moving arm within the limits (from the commanded state, as the watchdogs do), tells
  ``protective_stop`` and holds it, targets and retreats meanwhile remembered; once the person
  is clear it tells ``protective_resume`` and carries on (to the target, home). A tool speed
  limit that changes while the arm moves retimes the running motion under it, planned from the
  commanded state, and every new plan keeps the limit in force (slow near the hand by
  construction, not only braked afterwards).

:func:`make_policy` is the composition root: it gives each part its own config slice;
:func:`retune` gives the parts a retuned tree's slices while they run.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from handover.config import Config, MotionConfig
from handover.fsm import Event, State
from handover.motion.actions import Actions, Mode
from handover.motion.clear_view import ClearView
from handover.motion.commander import ArmCommander
from handover.motion.grasp import GraspSequence
from handover.motion.planner import MotionPlanner
from handover.motion.robot import PandaRobot
from handover.motion.separation import SeparationGuard
from handover.motion.strategies import Strategy, make_strategy
from handover.motion.timing import Limits
from handover.motion.waiting import HandView
from handover.motion.watchdogs import JointStateWatchdog, PerceptionWatchdog
from handover.occlusion import ArmModel
from handover.safety.arm import ArmGeometry
from handover.safety.person import PersonGeometry
from handover.safety.separation import SeparationMonitor

HOMING = (Mode.TO_HOME, Mode.HOME_AFTER_GRASP)
GOING = (Mode.TO_TARGET, *HOMING)  # the modes whose motion a protective stop interrupts and resumes


class MotionPolicy:
    """Targets, events, joint states and ticks in, :class:`Actions` out.

    ``motion`` gives the distances of Algorithms 4 and 12 (``near_target``, ``target_reached``)
    and ``home_tolerance``; with ``keep_reaching`` target_reached does not grasp and every
    target is taken ``hover`` higher."""

    def __init__(
        self,
        motion: MotionConfig,
        strategy: Strategy,
        arm: ArmCommander,
        joints: JointStateWatchdog,
        perception: PerceptionWatchdog,
        grasp: GraspSequence,
        clear_view: ClearView,
        separation: SeparationGuard,
        keep_reaching: bool,
    ):
        self.m, self.strategy, self.arm, self.keep_reaching = motion, strategy, arm, keep_reaching
        self.joints, self.perception, self.grasp, self.clear_view = joints, perception, grasp, clear_view
        self.separation = separation
        self.state = State.STOPPED
        self._state_seq = 0
        self.mode = Mode.NONE
        self.target: np.ndarray | None = None  # the pose the arm is moving to (4x4)
        self._started_seq = -1  # the state count when motion_started went out
        self._near_sent = False
        self._resume: Mode | None = None  # what stale joint states stopped, to carry on with
        self._cleared = False  # this hold has tried its clear view
        self._protected = False  # braked and holding for the person (protective stop)
        self._plan_speed: float | None = None  # the tool speed limit the running plan keeps [m/s]
        self._via: np.ndarray | None = None  # xyz the plans to a target pass through (a grasp given up)

    @property
    def planner(self) -> MotionPlanner:
        return self.arm.planner

    @planner.setter
    def planner(self, planner: MotionPlanner) -> None:
        self.arm.planner = planner

    @property
    def robot(self) -> PandaRobot:
        return self.arm.robot

    # -- inputs ----------------------------------------------------------------------------
    def on_state(self, state: State) -> None:
        self.state = state
        self._state_seq += 1

    def on_joint_state(self, q: np.ndarray, v: np.ndarray, now: float, stamp: float | None = None) -> None:
        """Joint positions and velocities measured at ``stamp`` [s, this clock], heard at ``now``:
        the arm's state is taken at its measurement, so that a joint state that comes late is
        not mistaken for an arm behind its command. A stamp that is missing (None or 0),
        ahead of ``now`` or older than the joint-state timeout (a robot clock off) counts as ``now``."""
        fits = stamp is not None and 0.0 < stamp <= now and now - stamp < self.m.joint_state_timeout
        self.arm.on_joint_state(q, v, stamp if fits else now)
        self.joints.heard()

    def on_view(self, view: HandView) -> None:
        """The hand's last keypoints with the camera they were seen by (clear view)."""
        self.clear_view.view = view

    def on_person(self, person: PersonGeometry) -> None:
        """The person's geometry in panda_link0 (the separation monitor's input)."""
        self.separation.on_person(person)

    def on_perception(self, now: float) -> None:
        """A box arrived (/3d_object_bb, whatever its score): perception is alive."""
        self.perception.on_perception(now)

    def on_frame(self, now: float) -> None:
        """A colour frame arrived: the camera is alive."""
        self.perception.on_frame(now)

    def stale_perception(self, now: float) -> str | None:
        """Why the arm must not move on toward the hand now, or None."""
        return self.perception.stale(now, self.state)

    def on_event(self, event: Event, now: float) -> Actions:
        out = Actions()
        if self.state is State.STOPPED:
            return out  # nothing moves before `start`
        if event is Event.MOVING_AWAY_TO_HOME and not self.grasping:
            self.strategy.on_move_away(self, now, out)
        return out

    def on_grasp_result(self, held: bool, now: float) -> Actions:
        """The gripper's answer to the grasp: holding the object, ``grasped`` and home at the
        next tick; holding nothing, the arm still goes home, with ``grasp_failed`` and no ``end``."""
        out = Actions()
        if self.grasping:
            if held:
                self.grasp.held(now)
            else:
                self.grasp.failed(out)
        return out

    def on_target(self, target: np.ndarray, now: float) -> Actions:
        out = Actions()
        self.strategy.on_target(self, self._hovered(target), now, out)
        return out

    def _hovered(self, target: np.ndarray) -> np.ndarray:
        """keep_reaching: ``target`` raised ``hover`` along panda_link0 z (where the arm waits:
        no grasp follows, and fingers open around the object would be in the way of a hand
        moving on); grasp mode: ``target`` itself."""
        if not self.keep_reaching:
            return target
        raised = target.copy()
        raised[2, 3] += self.m.hover
        return raised

    # -- the periodic check (Algorithms 4 and 12, the watchdogs, the grasp sequence) -------
    def on_tick(self, now: float) -> Actions:
        out = Actions()
        self.joints.tick(now)
        if not self.joints.fresh(now):
            self._joint_states_lost(now, out)
        elif self._not_followed(now, out):
            pass  # planned again from the joint states
        elif self._protect(now, out):
            pass  # stopped, or still holding, for the person
        elif self._resume is not None:
            self._carry_on(now, out)
        elif self._hold(now, out):
            pass  # stopped, or still holding, on stale perception
        elif self.mode is Mode.TO_TARGET and self.state in (State.MOVING, State.REACHING):
            self._check_target(now, out)
        elif self.mode is Mode.GRASPING and self.state is State.TRACKING:
            self.grasp.open(out)  # hand_moved came from elsewhere while closing: the grasp is given up
            self.mode = Mode.NONE
        elif self.mode is Mode.GRASPING and self.grasp.closed(now):
            if self.grasp.holds:
                out.events.append(Event.GRASPED)
            self._go(now, out, Mode.HOME_AFTER_GRASP)
        elif not self.arm.moving(now) and self.mode in HOMING:
            self._arrived_home(out, now)
        return out

    def _joint_states_lost(self, now: float, out: Actions) -> None:
        """Stop with a braking trajectory from the commanded state, or, when nothing commanded
        is known, the controller's empty-trajectory stop (a hard stop on franka_ros); remember
        what was stopped."""
        if self.arm.moving(now) or self.mode is not Mode.NONE:
            if self.arm.commanded:
                self.arm.brake(now, out)
            else:
                out.stop = True
            out.warnings.append("joint states missing or stale: stopping the arm")
            if self.mode is not Mode.NONE:
                self._resume = self.mode
            self.mode = Mode.NONE
        # What the arm does is not known until joint states are back (the robot's own guard may
        # have braked it): plan from what they then say.
        self.arm.forget()

    def _not_followed(self, now: float, out: Actions) -> bool:
        """The joints have left the commanded state by more than ``follow_tolerance`` (the
        controller refused a command and stopped): forget the command and carry on from what
        the joint states say (to the target, home), as after their loss. True when it did."""
        gap = self.arm.off_command()
        if gap <= self.m.follow_tolerance:
            return False
        out.warnings.append(
            f"the arm is {gap:.3f} rad off its command (the controller is not playing it): "
            "planning again from the joint states"
        )
        self.arm.forget()
        self._resume, self.mode = self.mode, Mode.NONE
        self._carry_on(now, out)
        return True

    def _carry_on(self, now: float, out: Actions) -> None:
        """Joint states are back: go on with what their loss stopped, unless the FSM has moved on
        since (a new target then plans by itself). A motion to the target goes on in TRACKING
        too (its MOVING not heard yet, or hand_moved): no new target may come while the hand is
        hidden, and MOVING would then find the arm standing with nothing to reach."""
        mode, self._resume = self._resume, None
        if mode is Mode.TO_TARGET and self.state in (State.TRACKING, State.MOVING, State.REACHING):
            self._go(now, out, Mode.TO_TARGET, self.target)
        elif mode in (Mode.HELD, Mode.GRASPING):
            self.mode = mode  # still waiting for perception / the hand closes on its own
        elif mode in HOMING:
            self._go(now, out, mode)

    def _protect(self, now: float, out: Actions) -> bool:
        """The separation monitor's verdict on the commanded motion: a stop brakes a moving arm
        and holds it (protective_stop); the first verdict without one resumes (protective_resume);
        a changed tool speed limit retimes a motion under way. True when this tick is spent."""
        verdict = self.separation.check(*self.arm.current(now), now)
        if verdict is None:
            return False
        stop = verdict.tool_speed_limit == 0.0
        if self._protected:
            if not stop:
                self._protected = False
                out.events.append(Event.PROTECTIVE_RESUME)
                self._carry_on_after_stop(now, out)
            return True
        if stop and (self.arm.moving(now) or self.mode in GOING):
            self.arm.brake(now, out)
            self._protected = True
            out.events.append(Event.PROTECTIVE_STOP)
            out.warnings.append(f"protective stop ({verdict.nearest}): {verdict.reason}")
            return True
        if not stop and self.mode in GOING and self.arm.moving(now) and self.separation.tool_speed != self._plan_speed:
            self._retime(now, out)
        return False

    def _carry_on_after_stop(self, now: float, out: Actions) -> None:
        """The person is clear: go on with what the protective stop interrupted, or with what
        came meanwhile (a target in TRACKING, a retreat)."""
        if self.mode is Mode.TO_TARGET and self.state in (State.TRACKING, State.MOVING, State.REACHING):
            self._go(now, out, Mode.TO_TARGET, self.target)
        elif self.mode in HOMING:
            self._go(now, out, self.mode)
        elif self.mode is Mode.TO_TARGET:
            self.mode = Mode.NONE  # the hand has gone meanwhile (IDLE, NO_OBJECT)

    def _retime(self, now: float, out: Actions) -> None:
        """Plan the motion under way again, from the commanded state, under the tool speed
        limit now in force (no event: the FSM's state and the target stay)."""
        speed = self.separation.tool_speed
        if self.mode is Mode.TO_TARGET:
            via = self._lift_via(now)
            sent = self.arm.move(now, out, lambda q, v: self.planner.to_pose(q, v, self.target, speed, via), "retimed")
        else:
            home = self.robot.home
            sent = self.arm.move(now, out, lambda q, v: self.planner.to_joints(q, v, home, tool_speed=speed), "home")
        if sent:
            self._plan_speed = speed
        else:
            self.mode = Mode.NONE

    def _hold(self, now: float, out: Actions) -> bool:
        """Stop and hold an arm moving toward the hand on stale input; resume when fresh.
        True when this tick is spent (stopped or still holding)."""
        why = self.stale_perception(now)
        if why is not None and self.mode is Mode.TO_TARGET:
            self.arm.brake(now, out)
            out.events.append(Event.PERCEPTION_STALE)
            out.warnings.append(why + ": stopping the arm")
            self.mode, self._cleared = Mode.HELD, False
            return True
        if self.mode is not Mode.HELD:
            return False
        if why is None and self.state in (State.MOVING, State.REACHING):
            self._go(now, out, Mode.TO_TARGET, self.target)  # perception is back: on to the target
        elif not self._cleared and not self.arm.moving(now):  # braked: maybe the arm itself hides the hand
            self._cleared = True
            if self.clear_view.cfg.when_held:
                self.clear_view.move(now, out, self.arm, self.target, self.separation.tool_speed)
        return True

    def _check_target(self, now: float, out: Actions) -> None:
        """Algorithms 4, 12: near_target once while MOVING, target_reached -> grasp (or, in
        keep_reaching, wait, clear of the hand's view if that helps)."""
        distance = float(np.linalg.norm(self.robot.tcp(self.arm.measured)[:3, 3] - self.target[:3, 3]))
        if distance < self.m.near_target and not self._near_sent and self.state is State.MOVING:
            out.events.append(Event.NEAR_TARGET)
            self._near_sent = True
        if distance >= self.m.target_reached:
            return
        out.events.append(Event.TARGET_REACHED)
        if self.keep_reaching:
            self.mode = Mode.NONE
            view = self.clear_view
            if view.cfg.after_reach and view.move(now, out, self.arm, self.target, self.separation.tool_speed):
                view.rested = self.target[:3, 3].copy()
            return
        self.grasp.close(now, out, self.arm)
        self.mode = Mode.GRASPING

    def _arrived_home(self, out: Actions, now: float) -> None:
        if np.max(np.abs(self.arm.measured - self.robot.home)) > self.m.home_tolerance:
            return  # the trajectory is over but the arm has not settled yet
        mode, self.mode = self.mode, Mode.NONE
        if mode is Mode.HOME_AFTER_GRASP:
            self.grasp.end(out)
        else:
            self.strategy.on_home(self, now, out)

    # -- what strategies call --------------------------------------------------------------
    @property
    def grasping(self) -> bool:
        """The grasp sequence is under way (closing, or home with the object)."""
        return self.mode in (Mode.GRASPING, Mode.HOME_AFTER_GRASP)

    def go_to(self, now: float, out: Actions, target: np.ndarray) -> bool:
        """Plan from the commanded state to ``target`` (4x4), send, tell motion_started and open
        the hand; on failure stop, log, report. True when sent."""
        return self._go(now, out, Mode.TO_TARGET, target)

    def go_home(self, now: float, out: Actions) -> bool:
        """Plan home from the commanded state and send (Mode.TO_HOME: the strategy's on_home
        follows on arrival); on failure stop, log, report. True when sent."""
        return self._go(now, out, Mode.TO_HOME)

    def yield_to(self, now: float, out: Actions, target: np.ndarray, lift: float = 0.0) -> bool:
        """Give the descent or the closing up while the fingers do not hold the object yet:
        hand_moved (REACHING / MOVING_DOWN -> TRACKING), open the hand, plan to ``target`` from
        the commanded state (motion_started -> MOVING). With ``lift`` [m], in grasp mode, that
        plan and every replan to a target until the tool has risen there pass the point ``lift``
        straight above the tool: the hand leaves from under open fingers, and a path straight to
        where it goes would sweep them through it (keep_reaching follows the hand as it is).
        False, with nothing done, once the hand has closed or without fresh joint states (a stop
        is all that is known then)."""
        closing = self.mode is Mode.GRASPING and not self.grasp.closed(now)
        if not (closing or self.mode in (Mode.TO_TARGET, Mode.HELD)) or not self.joints.fresh(now):
            return False
        out.events.append(Event.HAND_MOVED)
        self.grasp.open(out)
        self.mode = Mode.NONE
        if lift > 0.0 and not self.keep_reaching:
            self._via = self.robot.tcp(self.arm.current(now)[0])[:3, 3] + [0.0, 0.0, lift]
        self.go_to(now, out, target)
        return True

    def _lift_via(self, now: float) -> np.ndarray | None:
        """The via point of a grasp given up, until the commanded tool has risen to it (within
        ``target_reached``, as at a target)."""
        if (
            self._via is not None
            and self.robot.tcp(self.arm.current(now)[0])[2, 3] >= self._via[2] - self.m.target_reached
        ):
            self._via = None
        return self._via

    def awaiting_moving(self) -> bool:
        """motion_started is out but no /state has arrived since: a target now is not a change."""
        return self.mode is Mode.TO_TARGET and self._started_seq == self._state_seq

    def resting_at(self, target: np.ndarray) -> bool:
        """keep_reaching: the arm rests at this target already; planning again would only loop
        motion_started / target_reached while the hand stays still."""
        if not self.keep_reaching or self.mode is not Mode.NONE or self.arm.measured is None:
            return False
        still = self.clear_view.still_there(target)  # waiting clear of the hand
        if still is not None:
            return still
        return float(np.linalg.norm(self.robot.tcp(self.arm.measured)[:3, 3] - target[:3, 3])) < self.m.target_reached

    def _go(self, now: float, out: Actions, mode: Mode, target: np.ndarray | None = None) -> bool:
        """Plan to ``target`` or, without one, home, under the tool speed limit in force, and
        enter ``mode``; False when not sent. During a protective stop nothing is planned: the
        mode and the target are kept for the resume."""
        if self._protected:
            self.mode = mode
            if target is not None:
                self.target = target
            return False
        if not self.joints.fresh(now):
            return self.arm.refuse(now, out, "no fresh joint states: not planning from a guess")
        speed = self.separation.tool_speed
        if target is None:
            self._via = None
            home = self.robot.home
            sent = self.arm.move(now, out, lambda q, v: self.planner.to_joints(q, v, home, tool_speed=speed), "home")
        else:
            via = self._lift_via(now)
            sent = self.arm.move(now, out, lambda q, v: self.planner.to_pose(q, v, target, speed, via), "to the target")
        if not sent:
            self.mode = Mode.NONE
            return False
        self.mode, self._plan_speed = mode, speed
        if target is not None:
            self.target, self._near_sent, self._started_seq = target, False, self._state_seq
            self.clear_view.rested = None
            out.events.append(Event.MOTION_STARTED)
            self.grasp.open(out)
        return True


def make_policy(
    cfg: Config, planner: MotionPlanner | None = None, clock: Callable[[], float] | None = None
) -> MotionPolicy:
    """The policy for ``motion.strategy``, its parts built from their config slices; ``planner``
    defaults to a :class:`MotionPlanner`, ``clock`` as for :class:`ArmCommander`."""
    m = cfg.motion
    planner = planner or MotionPlanner(m)
    monitor = SeparationMonitor(cfg.safety, ArmGeometry(planner.robot)) if cfg.safety.separation.enabled else None
    return MotionPolicy(
        m,
        make_strategy(m),
        ArmCommander(planner, m.timing, m.failure_period, clock),
        JointStateWatchdog(m.joint_state_timeout, m.joint_state_gap),
        PerceptionWatchdog(_perception_timeout(cfg), cfg.watchdog.frame_timeout),
        GraspSequence(m.gripper, m.start_after_end),
        ClearView(
            m.clear_view,
            cfg.occlusion.wait_offsets,
            ArmModel.from_config(cfg.occlusion),
            still=m.target_reached,
        ),
        SeparationGuard(monitor),
        keep_reaching=cfg.fsm.keep_reaching,
    )


def retune(policy: MotionPolicy, cfg: Config) -> None:
    """Give the running ``policy`` the thresholds of ``cfg`` a lab tunes live: the strategy's
    replan_thr, the perception watchdog's timeouts, the speed profile's scaling (from the next
    plan on) and the clear view's gain. What the parts hold (the running trajectory, a pending
    target, the watchdogs' last inputs) is kept."""
    m = cfg.motion
    policy.m = m
    policy.strategy.retune(m)
    policy.perception.perception_timeout = _perception_timeout(cfg)
    policy.perception.frame_timeout = cfg.watchdog.frame_timeout
    policy.planner.limits = Limits.from_config(m)
    policy.clear_view.cfg = m.clear_view


def _perception_timeout(cfg: Config) -> float:
    """The box watchdog's timeout [s]: with prediction the pose planner bridges gaps up to its
    horizon, so the arm keeps going as long as the estimate does."""
    est = cfg.perception.estimator
    return est.gap_horizon if est.predict else cfg.watchdog.perception_timeout
