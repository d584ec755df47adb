"""The perception chain (SPEC 4, 5): hand keypoints and palm plane, object segmentation,
the oriented box on the palm and the grasp target. ROS-free; the nodes in handover.ros call it."""


class PerceptionError(ValueError):
    """A frame the chain cannot use (bad depth, keypoints outside the image, too few object
    points...): the node logs the message, throttled, publishes nothing for it and goes on."""


class EventOnce:
    """Sends each event at most once per FSM state: nodes react every frame, but the FSM needs
    one event; a new /state re-arms it (so a dropped event is sent again in the next state)."""

    def __init__(self) -> None:
        self._sent: set[object] = set()

    def __call__(self, event: object) -> bool:
        """True the first time ``event`` is asked for since the last state change."""
        if event in self._sent:
            return False
        self._sent.add(event)
        return True

    def state_changed(self) -> None:
        self._sent.clear()
