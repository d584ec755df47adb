"""The perception chain (SPEC 4, 5): hand keypoints and palm plane, object segmentation,
the oriented box on the palm and the grasp target. ROS-free; the nodes in handover.ros call it."""

import math


class PerceptionError(ValueError):
    """A frame the chain cannot use (bad depth, keypoints outside the image, too few object
    points...): the node logs the message, throttled, publishes nothing for it and goes on."""


class EventOnce:
    """Sends each event once per FSM state: nodes react every frame, but the FSM needs one
    event; a new /state re-arms it. While the state stays the same the event is sent again
    every ``repeat`` s: an event published while the FSM's subscription is still connecting is
    lost, and a state that waits for it (IDLE for hand_seen) would otherwise wait for ever. The
    FSM ignores an event that has no transition, so a repeat that crosses a state change is
    harmless."""

    def __init__(self, repeat: float = math.inf) -> None:
        self.repeat = repeat
        self._sent: dict[object, float] = {}

    def __call__(self, event: object, now: float) -> bool:
        """True the first time ``event`` is asked for since the last state change, and again
        each ``repeat`` s after that while asked for."""
        if now - self._sent.get(event, -math.inf) < self.repeat:
            return False
        self._sent[event] = now
        return True

    def state_changed(self) -> None:
        self._sent.clear()
