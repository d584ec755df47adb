"""The ``occlusion`` node (thesis Algorithm 5, SPEC 6): the colour image with the arm drawn in.

Every frame on ``camera/color/image_raw`` goes out once on ``projected_rgb_topic``, with the
arm drawn from the ``joint_poses`` (PoseArray, camera optical frame) stamped for that frame;
:class:`~handover.occlusion.FrameMatcher` does the pairing and the short bounded wait. Without
camera_info or matching joint poses the frame passes through unchanged, with a throttled
warning. The header and the encoding (rgb8/bgr8) are kept; depth is not touched.

``python -m handover.ros.nodes.occlusion --bench [N]`` times the whole per-frame path
(message in, pairing, drawing, message out) on a synthetic 640x480 frame, without a master.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable

import numpy as np
import rospy
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import CameraInfo, Image

from handover.camera import Intrinsics
from handover.config import InputsConfig, OcclusionConfig, load
from handover.occlusion import ArmModel, FrameMatcher, Pairing, Released, project_arm
from handover.ros import topics, validate
from handover.ros.convert import (
    EncodingError,
    InputError,
    image_to_rgb,
    matrix_to_pose,
    pose_array_to_points,
    rgb_to_image,
)
from handover.ros.entry import spin
from handover.ros.health import NodeHealth, ThrottledLog
from handover.ros.params import load_config

NAME = "occlusion"
_DRAWABLE = ("rgb8", "bgr8")


class OcclusionRelay:
    """The node's logic on messages: callbacks in, images out through ``publish``.

    Callbacks come from several rospy threads; one lock keeps the matcher consistent and the
    output in arrival order. ``clock`` is the node's time (sim time under a bag); ``inputs``
    is what the node accepts (its ``time_jump`` guards the matcher's history).
    """

    def __init__(
        self,
        cfg: OcclusionConfig,
        inputs: InputsConfig,
        publish: Callable[[Image], None],
        clock: Callable[[], float],
    ):
        self.arm = ArmModel.from_config(cfg)
        self.colour = tuple(cfg.colour)
        self.matcher: FrameMatcher[Image] = FrameMatcher.from_config(cfg, inputs.time_jump)
        self.inputs = inputs
        self.intr: Intrinsics | None = None
        self.publish, self.clock = publish, clock
        self._log = ThrottledLog(cfg.warn_period)
        self._lock = threading.Lock()

    def warn(self, key: str, text: str) -> None:
        """A warning at most once per ``warn_period`` for each kind (rospy throttles per call site)."""
        self._log(key, rospy.logwarn, f"occlusion: {text}")

    def on_info(self, msg: CameraInfo) -> None:
        """Keep the intrinsics; InputError for a camera_info the node cannot use."""
        self.intr = validate.camera_info(msg, self.inputs)

    def on_poses(self, msg: PoseArray) -> None:
        """Pair the joint poses with their frames; InputError for a malformed PoseArray."""
        points = validate.points(pose_array_to_points(msg), self.inputs)
        try:
            self.arm.check(points)
        except ValueError as err:
            raise InputError(str(err)) from err
        with self._lock:
            self._send(self.matcher.add_poses(msg.header.stamp.to_sec(), points, self.clock()))

    def on_image(self, msg: Image) -> None:
        """Queue the frame for its joint poses; InputError for one whose data does not hold it."""
        validate.layout(msg, self.inputs)
        with self._lock:
            self._send(self.matcher.add_frame(msg.header.stamp.to_sec(), msg, self.clock()))

    def poll(self, _event=None) -> None:
        """Let out frames that waited ``max_wait`` for their joint poses (a rospy.Timer callback)."""
        with self._lock:
            self._send(self.matcher.poll(self.clock()))

    def _send(self, released: list[Released[Image]]) -> None:
        for note in self.matcher.take_notes():
            self.warn("time", note)
        for r in released:
            self.publish(self.render(r))

    def render(self, r: Released[Image]) -> Image:
        """The frame with the arm drawn in, or the frame itself when it cannot be drawn."""
        msg = r.frame
        if r.pairing is not Pairing.MATCHED:
            self.warn(r.pairing.value, f"frame at {msg.header.stamp.to_sec():.3f} s passed through: {r.pairing.value}")
            return msg
        if self.intr is None:
            self.warn("no_info", "no camera_info yet: frames pass through unchanged")
            return msg
        if msg.encoding not in _DRAWABLE:
            self.warn("encoding", f"cannot draw on {msg.encoding!r} images (rgb8, bgr8): passed through")
            return msg
        try:
            out, sil = project_arm(image_to_rgb(msg), self.intr, r.points, self.arm, self.colour)
        except (EncodingError, ValueError) as err:
            self.warn("image", f"frame passed through unchanged: {err}")
            return msg
        if sil.behind:
            self.warn("behind", f"link pairs {list(sil.behind)} behind the camera (or not finite) not drawn")
        return rgb_to_image(out, msg.header, msg.encoding)


class OcclusionNode:
    """The relay on the node's topics, with a timer that lets out frames whose poses are late."""

    def __init__(self) -> None:
        config = load_config()
        cfg = config.occlusion
        self.health = health = NodeHealth(NAME, config.liveness)
        pub = health.publisher(topics.PROJECTED, Image, queue_size=cfg.queue)
        self.relay = relay = OcclusionRelay(cfg, config.inputs, pub.publish, rospy.get_time)
        health.subscribe(topics.DEPTH_INFO, CameraInfo, relay.on_info, queue_size=1)
        health.subscribe(topics.JOINT_POSES, PoseArray, relay.on_poses, queue_size=cfg.queue)
        health.subscribe(topics.COLOUR, Image, relay.on_image, queue_size=cfg.queue, buff_size=1 << 24)
        self.timer = health.timer(cfg.poll_period, relay.poll, reset=True)
        rospy.loginfo(f"occlusion: drawing the arm into {pub.resolved_name} (max_wait {cfg.max_wait} s)")


def main() -> None:
    if "--bench" in sys.argv:
        bench(int(sys.argv[-1]) if sys.argv[-1].isdigit() else 500)
        return
    rospy.init_node(NAME)
    OcclusionNode()
    spin()


def bench(frames: int) -> None:
    """Median and p95 of the per-frame path, rgb8 and bgr8, arm reaching into a 640x480 frame."""
    config = load()
    cfg = config.occlusion
    drawn = {encoding: 0 for encoding in _DRAWABLE}  # count, do not keep: 1 MB a frame
    sent: list[Image] = []

    def count(msg: Image) -> None:
        drawn[msg.encoding] += msg is not sent[-1]  # a frame passed through is the input itself

    relay = OcclusionRelay(cfg, config.inputs, count, time.monotonic)
    relay.intr = Intrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)
    rng = np.random.default_rng(0)
    # An arm-like chain of link origins crossing the image at 0.5-1 m.
    base = np.array([[-0.6, 0.4, 0.45], [-0.55, 0.13, 0.27], [-0.55, 0.13, 0.27], [-0.45, 0.0, 0.35]])
    tail = np.linspace([-0.35, -0.1, 0.45], [0.05, 0.05, 0.8], 7)
    chain = np.vstack((base, tail))
    rgb = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    poses = PoseArray()
    for encoding in _DRAWABLE:
        times = []
        for _ in range(frames):
            image = rgb_to_image(rgb, encoding=encoding)
            image.header.stamp = poses.header.stamp = rospy.Time.from_sec(1.0 + sum(drawn.values()) / 30)
            poses.poses = [matrix_to_pose(_translation(p)) for p in chain + rng.normal(0, 0.01, chain.shape)]
            sent[:] = [image]
            start = time.perf_counter()
            relay.on_poses(poses)
            relay.on_image(image)
            times.append(time.perf_counter() - start)
        ms = np.array(times) * 1e3
        print(
            f"occlusion per frame ({encoding}, {frames} frames): median {np.median(ms):.2f} ms, "
            f"p95 {np.percentile(ms, 95):.2f} ms"
        )
    if set(drawn.values()) != {frames}:
        raise RuntimeError(f"not every frame was drawn and published once: {drawn}")


def _translation(p: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


if __name__ == "__main__":
    main()
