"""What the simulated controller refused, as its liveness reports count it.

A graph test judges the commands' limits and continuity at their stamps (CommandChecker without
arrival times): the test node's own callbacks lag under load, so its arrival time is not the
controller's. Whether a command came too late for its switch is the controller's call, and a
refusal is counted on its liveness under the command topic.
"""

import json
import threading
import time

import rospy
from std_msgs.msg import String

from handover.ros import topics


class ControllerVerdicts:
    """Keeps sim_controller's latest refusal counts on ``command_topic`` (kind of reason -> count)."""

    def __init__(self, command_topic: str, period: float):
        self.topic, self.period = command_topic, period
        self._lock = threading.Lock()
        self._refused: dict[str, int] = {}
        self._reports = 0
        rospy.Subscriber(topics.LIVENESS, String, self._on_liveness, queue_size=100)

    def _on_liveness(self, msg: String) -> None:
        body = json.loads(msg.data)
        if body.get("node") == "sim_controller":
            with self._lock:
                self._refused = dict(body.get("refused", {}).get(self.topic, {}))
                self._reports += 1

    def refused(self) -> dict[str, int]:
        """The counts once a report newer than now has come (up to two periods' wait)."""
        with self._lock:
            seen = self._reports
        deadline = time.monotonic() + 2.0 * self.period
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self._lock:
                if self._reports > seen:
                    break
            time.sleep(0.05)
        with self._lock:
            return dict(self._refused)
