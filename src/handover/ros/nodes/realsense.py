"""The ``realsense`` node: a RealSense camera read with pyrealsense2 and published as
realsense2_camera (ros1-legacy) publishes it with ``align_depth:=true``, for a lab whose Debian
has no packaged driver.

- ``camera/color/image_raw``: rgb8, ``camera/color/camera_info``;
- ``camera/aligned_depth_to_color/image_raw``: 16UC1 millimetres (the driver converts a depth
  unit other than 1 mm), the depth aligned to the colour image by librealsense, and
  ``camera/aligned_depth_to_color/camera_info``: the colour camera's, as the driver copies it;
- both headers in ``frames.camera`` (camera_color_optical_frame) with one stamp per frame pair
  (the ROS time it arrived), camera_info with the stream's distortion as the driver names it
  (``equidistant`` with 4 coefficients for Kannala-Brandt, ``plumb_bob`` with 5 otherwise);
- ``tf_static``: camera_link (the depth camera's body, the driver's base) -> the colour optical
  frame and the aligned-depth frame, from the device's colour-to-depth extrinsics.

Topic names are relative (handover.ros.topics), so the launch's camera namespace moves them.
Without pyrealsense2 or a device the node logs one error line and exits cleanly.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from handover.camera import Intrinsics
from handover.config import CameraConfig, Config
from handover.geometry import OPTICAL_IN_LINK
from handover.ros import topics
from handover.ros.convert import camera_info, depth_to_image, driver_transforms, rgb_to_image
from handover.ros.entry import spin
from handover.ros.params import load_config

NAME = "realsense"
MM = 0.001  # [m] the depth unit the driver publishes


class CameraUnavailable(RuntimeError):
    """No camera to open: pyrealsense2 missing, no device attached, or the streams refused."""


@dataclass(frozen=True)
class Calibration:
    """What the colour stream's profile says: its intrinsics, distortion and place on the device."""

    intr: Intrinsics
    model: str  # camera_info's name for the distortion model
    coeffs: tuple[float, ...]
    colour_in_link: np.ndarray  # 4x4, the colour optical frame in camera_link


@dataclass(frozen=True)
class FramePair:
    """One colour frame and the depth aligned to it."""

    rgb: np.ndarray  # (h, w, 3) uint8 RGB
    depth: np.ndarray  # (h, w) uint16 in the device's depth unit


class FrameSource(Protocol):
    calibration: Calibration
    depth_unit: float  # [m] per depth value

    def next(self, timeout: float) -> FramePair | None:
        """The next pair, or None when none came within ``timeout`` seconds."""
        ...

    def close(self) -> None: ...


def distortion(model_name: str, coeffs: list[float]) -> tuple[str, tuple[float, ...]]:
    """A librealsense distortion model (its enum's name) as camera_info's name and coefficients."""
    if model_name == "kannala_brandt4":
        return "equidistant", tuple(float(c) for c in coeffs[:4])
    return "plumb_bob", tuple(float(c) for c in coeffs[:5])


def colour_in_link(rotation: list[float], translation: list[float]) -> np.ndarray:
    """The colour optical frame in camera_link from librealsense's colour-to-depth extrinsics
    (rotation column-major, translation in metres, both in the depth camera's optical axes)."""
    colour_in_depth = np.eye(4)
    colour_in_depth[:3, :3] = np.asarray(rotation, dtype=float).reshape(3, 3).T
    colour_in_depth[:3, 3] = translation
    return OPTICAL_IN_LINK @ colour_in_depth


def depth_mm(depth: np.ndarray, unit: float) -> np.ndarray:
    """Depth values in ``unit`` metres as uint16 millimetres (0 stays 0, beyond 65.5 m saturates)."""
    if abs(unit - MM) < 1e-9:
        return np.ascontiguousarray(depth, dtype=np.uint16)
    return np.clip(np.rint(depth.astype(np.float64) * (unit / MM)), 0, 65535).astype(np.uint16)


def messages(pair: FramePair, source: FrameSource, frame_id: str, stamp: rospy.Time) -> dict[str, object]:
    """One pair as the four messages of realsense2_camera with align_depth, keyed by topic."""
    cal = source.calibration
    header = Header(stamp=stamp, frame_id=frame_id)
    info = camera_info(cal.intr, header, cal.model, cal.coeffs)
    return {
        topics.COLOUR: rgb_to_image(pair.rgb, header),
        topics.COLOUR_INFO: info,
        topics.DEPTH: depth_to_image(depth_mm(pair.depth, source.depth_unit), header),
        topics.DEPTH_INFO: info,
    }


class Rs2Source:
    """A RealSense through pyrealsense2: colour (rgb8) and depth (z16) at ``cfg``'s size and rate,
    the depth aligned to the colour by librealsense."""

    def __init__(self, cfg: CameraConfig) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError as exc:
            raise CameraUnavailable("pyrealsense2 is not installed (requirements.txt pins it)") from exc
        if len(rs.context().query_devices()) == 0:  # at once: the pipeline takes ~15 s to say so
            raise CameraUnavailable("no RealSense device attached")
        self._pipeline = rs.pipeline()
        wanted = rs.config()
        wanted.enable_stream(rs.stream.color, cfg.width, cfg.height, rs.format.rgb8, cfg.fps)
        wanted.enable_stream(rs.stream.depth, cfg.width, cfg.height, rs.format.z16, cfg.fps)
        try:
            profile = self._pipeline.start(wanted)
        except RuntimeError as exc:
            raise CameraUnavailable(f"no RealSense streams {cfg.width}x{cfg.height} at {cfg.fps} Hz: {exc}") from exc
        self.depth_unit = float(profile.get_device().first_depth_sensor().get_depth_scale())
        colour = profile.get_stream(rs.stream.color).as_video_stream_profile()
        depth = profile.get_stream(rs.stream.depth)
        i = colour.get_intrinsics()
        model, coeffs = distortion(i.model.name, list(i.coeffs))
        extrinsics = colour.get_extrinsics_to(depth)
        self.calibration = Calibration(
            Intrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy),
            model,
            coeffs,
            colour_in_link(extrinsics.rotation, extrinsics.translation),
        )
        self._align = rs.align(rs.stream.color)

    def next(self, timeout: float) -> FramePair | None:
        ok, frames = self._pipeline.try_wait_for_frames(int(timeout * 1000))
        if not ok:
            return None
        aligned = self._align.process(frames)
        colour, depth = aligned.get_color_frame(), aligned.get_depth_frame()
        if not colour or not depth:
            return None
        return FramePair(np.asanyarray(colour.get_data()).copy(), np.asanyarray(depth.get_data()).copy())

    def close(self) -> None:
        self._pipeline.stop()


class RealsenseNode:
    """Publishes every pair ``source`` gives, from a thread of its own; a wait longer than
    ``camera.frame_timeout`` is one throttled warning and the wait goes on."""

    def __init__(self, source: FrameSource, cfg: Config) -> None:
        self.source, self.cfg = source, cfg
        self.publishers = {
            topic: rospy.Publisher(topic, kind, queue_size=1)
            for topic, kind in (
                (topics.COLOUR, Image),
                (topics.COLOUR_INFO, CameraInfo),
                (topics.DEPTH, Image),
                (topics.DEPTH_INFO, CameraInfo),
            )
        }
        self.broadcaster = tf2_ros.StaticTransformBroadcaster()
        self.broadcaster.sendTransform(driver_transforms(cfg, rospy.Time(0), source.calibration.colour_in_link))
        rospy.on_shutdown(source.close)
        threading.Thread(target=self.run, name="frames", daemon=True).start()
        intr, topic = source.calibration.intr, self.publishers[topics.COLOUR].resolved_name
        rospy.loginfo(f"{NAME}: {intr.width}x{intr.height} at {cfg.camera.fps} Hz on {topic}")

    def run(self) -> None:
        timeout = self.cfg.camera.frame_timeout
        while not rospy.is_shutdown():
            pair = self.source.next(timeout)
            if pair is None:
                rospy.logwarn_throttle(5.0, f"{NAME}: no frame from the camera for {timeout:.1f} s; waiting")
                continue
            for topic, msg in messages(pair, self.source, self.cfg.frames.camera, rospy.Time.now()).items():
                self.publishers[topic].publish(msg)


def main() -> None:
    rospy.init_node(NAME)
    cfg = load_config()
    try:
        source = Rs2Source(cfg.camera)
    except CameraUnavailable as exc:
        rospy.logerr(f"{NAME}: {exc}; the node exits (camera:=none takes an external driver or a bag)")
        return
    RealsenseNode(source, cfg)
    spin()
