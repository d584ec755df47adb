"""The clear view: where the arm waits near the hand decides whether the camera still sees it.

:class:`ClearView` moves a waiting arm (after target_reached in keep_reaching, with
``clear_view.after_reach``; once a hold on stale perception has braked, with
``clear_view.when_held``) to the standoff around the target
(``occlusion.wait_offsets``) that hides the fewest pixels of the hand's last keypoints, when that
hides ``clear_view.min_gain`` fewer than staying (:mod:`handover.motion.waiting` scores them).
While the arm rests clear of a target it reached, a target within ``still`` of that one is the
hand still where it was, not a reason to go back over it; ``still`` is the tolerance the arm
keeps over a target (``motion.target_reached``), so that it follows a hand that moves on as
soon from the standoff as from over the hand.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from handover.config import ClearViewConfig
from handover.motion.actions import Actions
from handover.motion.commander import ArmCommander
from handover.motion.planner import PlanningError
from handover.motion.waiting import HandView, least_occluding, standoff_candidates
from handover.occlusion import ArmModel


class ClearView:
    """The standoff that keeps the hand in view, and whether the arm rests at one."""

    def __init__(self, cfg: ClearViewConfig, wait_offsets: Sequence[float], arm: ArmModel, still: float):
        self.cfg, self.wait_offsets, self.arm, self.still = cfg, wait_offsets, arm, still
        self.view: HandView | None = None  # the hand as last seen
        self.rested: np.ndarray | None = None  # the target reached, the arm waiting clear of it

    def move(
        self,
        now: float,
        out: Actions,
        commander: ArmCommander,
        target: np.ndarray | None,
        tool_speed: float | None,
    ) -> bool:
        """Move to the standoff around ``target`` (4x4) that keeps the hand in view, when staying
        hides ``min_gain`` hand pixels more, the tool no faster than ``tool_speed`` [m/s] (the
        separation monitor's limit, None for none; required: the standoff is next to the hand);
        True when that move was sent."""
        c = self.cfg
        if self.view is None or target is None:
            return False
        robot, planner = commander.robot, commander.planner
        here = planner.stop(*commander.current(commander.switch(now))).end
        view, mask = self.view, self.view.mask(c.grow)
        candidates = standoff_candidates(robot, target, here, self.wait_offsets)
        if not candidates:
            return False
        _, hidden_here = least_occluding([here], mask, view.intr, view.camera_in_base, robot, self.arm)
        best, hidden = least_occluding(candidates, mask, view.intr, view.camera_in_base, robot, self.arm)
        if hidden_here - hidden < c.min_gain:
            return False
        hand = target[:3, 3]
        try:
            traj, start = commander.plan(
                now,
                lambda q0, v0: commander.planner.to_joints(q0, v0, best, keepout=hand, tool_speed=tool_speed),
            )
        except PlanningError as err:
            out.warnings.append(f"no path to a clear view: {err}")
            return False
        commander.send(out, traj, start)
        return True

    def still_there(self, target: np.ndarray) -> bool | None:
        """Resting clear of a reached target: whether ``target`` is the same hand; None when not resting."""
        if self.rested is None:
            return None
        return float(np.linalg.norm(self.rested - target[:3, 3])) < self.still
