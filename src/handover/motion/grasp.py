"""The grasp sequence: stop at the target, close the hand, wait until the gripper says it holds
the object or ``close_time`` has passed (then the policy tells ``grasped``), and once home
``end`` (and ``start``).

:class:`GraspSequence` holds the hand's side of it (the width last commanded, when closing is
over) and the events that end a handover; the policy brings the arm home in between. With
``start_after_end`` the ``start`` after ``end`` (MOVING_DOWN -> IDLE) lets the next cycle begin
by itself. franka_ros answers a grasp when its fingers stop, and the simulation once its fingers
are at the grasp's width: holding the object, the wait is over at once (a 0.1 m/s grasp takes a
few tenths of a second, not the whole ``close_time``, which is left for a gripper that does not
answer); holding nothing (franka only), it is ``grasp_failed`` at once and, home again,
``start`` without ``end``: no handover was made.
"""

from __future__ import annotations

from handover.config import GripperConfig
from handover.fsm import Event
from handover.motion.actions import Actions
from handover.motion.commander import ArmCommander


class GraspSequence:
    """The gripper and the steps of a grasp."""

    def __init__(self, gripper: GripperConfig, start_after_end: bool):
        self.gripper, self.start_after_end = gripper, start_after_end
        self._open: bool | None = None  # the hand as last commanded; None = not yet
        self._closed_at = 0.0  # [s] when the hand will have closed
        self._failed = False  # the gripper said this grasp holds nothing

    def open(self, out: Actions) -> None:
        """Open the hand (a motion toward a target), unless it is open already."""
        self._width(out, True)

    def close(self, now: float, out: Actions, arm: ArmCommander) -> None:
        """At the target: stop the arm and close the hand."""
        arm.brake(now, out)
        self._width(out, False)
        self._closed_at = now + self.gripper.close_time
        self._failed = False

    @property
    def holds(self) -> bool:
        """No answer said this grasp holds nothing."""
        return not self._failed

    def held(self, now: float) -> None:
        """The gripper holds the object: the hand is closed now."""
        self._closed_at = min(self._closed_at, now)

    def failed(self, out: Actions) -> None:
        """The gripper holds nothing: tell ``grasp_failed``; home again there is no ``end``."""
        self._failed = True
        out.events.append(Event.GRASP_FAILED)
        out.warnings.append("the gripper holds nothing: no handover; going home")

    def closed(self, now: float) -> bool:
        """The gripper said it holds the object, or the hand has had ``close_time`` to close:
        time to go home."""
        return now >= self._closed_at

    def end(self, out: Actions) -> None:
        """Home: with the object the handover is over (``end``); without, it was not made."""
        if self.holds:
            out.events.append(Event.END)
        if self.start_after_end:
            out.events.append(Event.START)

    def _width(self, out: Actions, open_: bool) -> None:
        if self._open is not open_:
            self._open = open_
            out.gripper = self.gripper.open_width if open_ else self.gripper.closed_width
