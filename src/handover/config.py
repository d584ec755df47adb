"""One typed tree of parameters, loaded from ``config/handover.yaml``.

The YAML file is the single source of every threshold: the dataclasses below carry no
defaults, so a missing key or a misspelt one fails at start-up instead of silently falling
back to a value nobody chose. Nodes get the same tree from the parameter server
(``handover.ros.params``); library code and tests read the file directly.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from pathlib import Path
from typing import Any

import yaml
from catkin.find_in_workspaces import find_in_workspaces

from handover.camera import Intrinsics

CONFIG_FILE = "config/handover.yaml"  # under the package folder


@functools.cache
def package_dir() -> Path:
    """The package's folder of run-time files (config/, launch/, rviz/, data/, models/): the
    source tree behind a devel space, ``share/handover`` of an install space.

    Asked of catkin's workspaces, those of the sourced setup file (``CMAKE_PREFIX_PATH``), so the
    same code finds its files in either space; the source space's links lead to the repository.
    """
    found = find_in_workspaces(search_dirs=["share"], project="handover", path=CONFIG_FILE, first_match_only=True)
    if not found:
        raise FileNotFoundError(
            f"no {CONFIG_FILE} of the handover package in the sourced catkin workspaces "
            "(source build/env.sh, or an install space's setup.bash)"
        )
    return Path(found[0]).resolve().parents[1]


def default_path() -> Path:
    """The package's own parameter file."""
    return package_dir() / CONFIG_FILE


class ConfigError(ValueError):
    """A parameter tree that does not match the schema below."""


@dataclasses.dataclass(frozen=True)
class FsmConfig:
    """State machine variant (SPEC 3)."""

    reaching: bool
    keep_reaching: bool


@dataclasses.dataclass(frozen=True)
class TimerConfig:
    """Retreat timer (Algorithm 7)."""

    retreat_delay: float
    period: float


@dataclasses.dataclass(frozen=True)
class OcclusionConfig:
    """The arm drawn into the colour image (Algorithm 5) and the frame/joint-pose pairing."""

    radii: tuple[float, ...]
    skip_pairs: tuple[int, ...]
    colour: tuple[int, ...]
    joint_circles: bool
    near_clip: float
    match_tolerance: float
    max_wait: float
    history: int
    poll_period: float
    warn_period: float
    queue: int
    wait_offsets: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class FramesConfig:
    """Frame names and the lab's static transforms (SPEC 7)."""

    base: str
    camera: str
    marker_table: str
    camera_link: str
    marker_table_in_base: tuple[float, ...]
    camera_link_in_marker_table: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    """The streams the realsense node asks the camera for."""

    width: int
    height: int
    fps: int
    frame_timeout: float


@dataclasses.dataclass(frozen=True)
class HandsConfig:
    """MediaPipe HandLandmarker and the palm plane (SPEC 4)."""

    model_path: str
    landmarks: str
    num_hands: int
    min_detection_confidence: float
    min_presence_confidence: float
    min_tracking_confidence: float
    palm_landmarks: tuple[int, ...]
    normal_source: str
    normal_window: float
    lost_after: float
    mirrored_labels: bool
    finger_open_ratio: float
    min_open_fingers: int
    max_facing_angle: float


@dataclasses.dataclass(frozen=True)
class ExtractorConfig:
    """Hand position (eq. 2.1) and the region-of-interest cube (SPEC 4)."""

    knuckles: tuple[int, ...]
    min_depth: float
    max_depth: float
    min_depth_keypoints: int
    depth_split: float
    max_stray_keypoints: int
    max_scale_ratio: float
    cube_delta: float
    topic_queue: int
    sync_queue: int
    sync_slop: float


@dataclasses.dataclass(frozen=True)
class SegmentConfig:
    """Object segmentation inside the region of interest: ``depth`` (default) or ``yolo``."""

    method: str
    palm_keypoints: tuple[int, ...]
    palm_quantile: float
    palm_plane_threshold: float
    palm_plane_iterations: int
    palm_plane_min_inliers: int
    palm_plane_max_points: int
    palm_plane_max_angle: float
    palm_plane_rounds: int
    palm_plane_lower_share: float
    object_margin: float
    finger_keypoints: tuple[int, ...]
    finger_radius: float
    finger_height: float
    outline_margin: float
    outline_share: float
    max_view_angle: float
    yolo_weights: str
    yolo_confidence: float
    yolo_max_keypoint_share: float
    yolo_excluded_classes: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class BoxConfig:
    """Oriented box on the palm plane and its score (SPEC 4)."""

    outlier_neighbours: int
    outlier_radius: float
    voxel: float
    min_points: int
    score_period: float
    fast_alpha: float
    slow_alpha: float
    centre_alpha: float
    centre_gain: float


@dataclasses.dataclass(frozen=True)
class WorkspaceConfig:
    """Where pose_planner publishes targets: what a top-down grasp of the Panda can reach."""

    reach_centre_height: float
    max_reach: float
    min_radius: float
    min_height: float


@dataclasses.dataclass(frozen=True)
class TargetConfig:
    """Grasp-from-above target and reactivity (SPEC 5, Algorithm 2)."""

    lift: float
    top_down: tuple[float, ...]
    square_ratio: float
    small_side: float
    min_down_projection: float
    reactive_thr: float
    object_seen_score: float
    object_lost_score: float
    tf_timeout: float
    workspace: WorkspaceConfig


@dataclasses.dataclass(frozen=True)
class EstimatorConfig:
    """The hand/object state estimator; ``predict`` makes pose_planner aim at its prediction."""

    predict: bool
    measurement_noise: float
    acceleration_psd: float
    initial_velocity: float
    gate: float
    max_outliers: int
    motion_gate: float
    gap_horizon: float
    max_coast: float
    lead: float
    gap_after: float
    period: float
    model: str
    fit_lookback: float
    fit_durations: list[float]
    fit_trust: float


@dataclasses.dataclass(frozen=True)
class PerceptionConfig:
    """The perception chain: hand, object, box, target."""

    hands: HandsConfig
    extractor: ExtractorConfig
    segment: SegmentConfig
    box: BoxConfig
    target: TargetConfig
    estimator: EstimatorConfig
    no_frame_warn: float
    event_repeat: float


@dataclasses.dataclass(frozen=True)
class ScalingConfig:
    """One speed profile: fractions of the Panda's velocity and acceleration limits (SPEC 8)."""

    velocity_scaling: float
    acceleration_scaling: float


@dataclasses.dataclass(frozen=True)
class MotionProfilesConfig:
    """The selectable speed profiles; ``thesis`` keeps MoveIt's accidental 0.1."""

    thesis: ScalingConfig
    fast: ScalingConfig


@dataclasses.dataclass(frozen=True)
class IkConfig:
    """Damped least-squares IK to a 6D target (the stand-in for MoveIt's IK)."""

    max_iterations: int
    position_tolerance: float
    rotation_tolerance: float
    damping: float
    max_step: float
    restarts: int
    seed: int


@dataclasses.dataclass(frozen=True)
class CollisionConfig:
    """Collision world: self pairs minus the SRDF's, the desk, the keep-out around the hand."""

    margin: float
    desk_top: float
    desk_center: tuple[float, ...]
    desk_size: tuple[float, ...]
    desk_exempt_links: tuple[str, ...]
    keepout_radius: float
    keepout_margin: float
    keepout_depth: float
    recheck_step: float


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """OMPL joint-space planning (straight segment first, then RRTConnect)."""

    resolution: float
    timeout: float
    range: float
    max_segment: float
    seed: int


@dataclasses.dataclass(frozen=True)
class TimingConfig:
    """TOPP-RA time parameterisation and the sampling of the trajectories sent."""

    gridpoints: int
    sample_period: float
    stop_min_speed: float
    rescale_rounds: int
    rescale_margin: float
    command_lead: float
    lead_margin: float


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    """The hand: opening widths and how long a grasp takes."""

    open_width: float
    closed_width: float
    close_time: float
    speed: float
    arrive_tolerance: float
    topic: str


@dataclasses.dataclass(frozen=True)
class SimControllerConfig:
    """The simulated joint_trajectory_controller (sim_controller node)."""

    rate: float
    start_tolerance: float
    limit_tolerance: float


@dataclasses.dataclass(frozen=True)
class RobotLinkConfig:
    """How the motion node talks to the robot: the simulated controller, or franka_ros's
    controller and gripper on a robot PC."""

    interface: str
    arm: str
    gripper: str
    server_timeout: float
    action_grace: float
    grasp_force: float
    grasp_speed: float
    epsilon_inner: float
    epsilon_outer: float
    heartbeat_rate: float
    clock_tolerance: float
    clock_window: float


@dataclasses.dataclass(frozen=True)
class ClearViewConfig:
    """The occlusion-aware waiting pose of the motion policy: where the camera sees the hand."""

    after_reach: bool
    when_held: bool
    grow: int
    min_gain: int


@dataclasses.dataclass(frozen=True)
class ReactiveConfig:
    """The reactive strategy (thesis Algorithms 3, 8, 9)."""

    replan_thr: float
    yield_grasp: bool
    yield_lift: float


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """The baseline strategy (thesis Algorithms 10-13)."""

    replan_thr: float


@dataclasses.dataclass(frozen=True)
class BenchConfig:
    """The planning benchmark (bench_planning): workspace box and the replan offsets; read by
    the benchmark only, never by the motion node."""

    targets: int
    replans: int
    workspace_min: tuple[float, ...]
    workspace_max: tuple[float, ...]
    max_yaw: float
    replan_offset_min: float
    replan_offset_max: float
    seed: int


@dataclasses.dataclass(frozen=True)
class MotionConfig:
    """The MoveIt stand-in: robot, strategy, limits, events, controller (SPEC 8)."""

    strategy: str
    profile: str
    profiles: MotionProfilesConfig
    velocity_limits: tuple[float, ...]
    acceleration_limits: tuple[float, ...]
    home: tuple[float, ...]
    tcp_frame: str
    near_target: float
    target_reached: float
    hover: float
    home_tolerance: float
    follow_tolerance: float
    joint_state_timeout: float
    joint_state_gap: float
    tick_rate: float
    failure_period: float
    joint_history: float
    tf_timeout: float
    start_after_end: bool
    command_topic: str
    ik: IkConfig
    collision: CollisionConfig
    planner: PlannerConfig
    timing: TimingConfig
    gripper: GripperConfig
    sim: SimControllerConfig
    robot: RobotLinkConfig
    clear_view: ClearViewConfig
    reactive: ReactiveConfig
    baseline: BaselineConfig


@dataclasses.dataclass(frozen=True)
class SceneMarksConfig:
    """The four cross marks on the desk (SPEC 9): x, y [m] in panda_link0 and the yaw [deg] of the
    long arm of the cross, which is the direction the fingers point at that mark."""

    A: tuple[float, ...]
    B: tuple[float, ...]
    C: tuple[float, ...]
    D: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class SceneTrajectoriesConfig:
    """Mark orders of the thesis's hand trajectories (Fig. 3.6) and of the lunge (L)."""

    N: str
    Z: str
    C: str
    L: str


@dataclasses.dataclass(frozen=True)
class SceneLungeConfig:
    """Trajectory L: the hand rests at its first mark while the arm sets off toward it, then
    moves toward the arm to its second mark at a person's reaching speed and offers there."""

    dwell: float
    speed: float


@dataclasses.dataclass(frozen=True)
class SceneProfileConfig:
    """How long the hand stays at each mark and how much it drifts while there."""

    first_dwell: float
    dwell: float
    sway: float


@dataclasses.dataclass(frozen=True)
class SceneProfilesConfig:
    """The experiments' hand timings (thesis 4.2.1-4.2.3) plus the shorter rests of rest5."""

    fluid: SceneProfileConfig
    rest15: SceneProfileConfig
    rest10: SceneProfileConfig
    rest5: SceneProfileConfig


@dataclasses.dataclass(frozen=True)
class SceneObjectConfig:
    """One thesis object (Fig. 3.4) as an analytic solid lying on the palm."""

    shape: str
    size: tuple[float, ...]
    colour: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class SceneObjectsConfig:
    """The three thesis objects."""

    marker: SceneObjectConfig
    jenga: SceneObjectConfig
    ball: SceneObjectConfig


@dataclasses.dataclass(frozen=True)
class SceneDepthConfig:
    """D415-like depth artefacts."""

    noise: float
    min_range: float
    max_range: float
    edge_jump: float
    edge_width: int
    edge_dropout: float
    speckle_rate: float
    speckle_size: int


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """The synthetic handover scene and its bags; ``camera`` serves colour and aligned depth."""

    rate: float
    camera: Intrinsics
    desk_height: float
    desk_colour: tuple[float, ...]
    desk_grain: float
    tape_colour: tuple[float, ...]
    tape_width: float
    tape_long: float
    tape_short: float
    marks: SceneMarksConfig
    trajectories: SceneTrajectoriesConfig
    lunge: SceneLungeConfig
    profiles: SceneProfilesConfig
    objects: SceneObjectsConfig
    depth: SceneDepthConfig
    transition_speed: float
    sway_period: float
    rest_speed: float
    palm_height: float
    palm_tilt: float
    hand_length: float
    object_offset: float
    compression: str
    start_time: float
    catalogue_profiles: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """Which bags (scene profile) and which FSM mode one thesis experiment uses."""

    scene: str
    mode: str


@dataclasses.dataclass(frozen=True)
class ExperimentsConfig:
    """The threshold sweep (thesis 3.6), experiments 1-3 (thesis 4.2) and the harder rest5 one."""

    sweep: ExperimentConfig
    exp1: ExperimentConfig
    exp2: ExperimentConfig
    exp3: ExperimentConfig
    exp4: ExperimentConfig


@dataclasses.dataclass(frozen=True)
class EvaluationConfig:
    """The run recorder, the metrics' tolerances and the experiments runner."""

    bag_dir: str
    run_dir: str
    results_dir: str
    bag_seed: int
    startup_timeout: float
    end_margin: float
    run_timeout_factor: float
    shutdown_timeout: float
    tcp_period: float
    reach_xy: float
    reach_z_max: float
    observe_xy: float
    planning_window: float
    handover_timeout: float
    thresholds: tuple[float, ...]
    plot_dpi: int
    experiments: ExperimentsConfig


@dataclasses.dataclass(frozen=True)
class PersonConfig:
    """The person's geometry from the hand keypoints (handover.safety.person)."""

    palm_ratio: float
    finger_ratio: float
    forearm_length: float
    forearm_radius: float
    forearm_halfwidth: float
    forearm_rows: int
    forearm_columns: int
    forearm_depth_step: float
    forearm_min_points: int
    forearm_min_extent: float
    forearm_min_elongation: float
    forearm_max_bend: float
    forearm_max_turn: float
    sensing_uncertainty: float
    velocity_window: float
    velocity_max_gap: float


@dataclasses.dataclass(frozen=True)
class SeparationConfig:
    """Speed and separation monitoring, ISO/TS 15066 (handover.safety.separation); ``enabled``
    switches the motion policy's use of it."""

    enabled: bool
    human_speed: float
    reaction_time: float
    stop_time: float
    intrusion: float
    robot_uncertainty: float
    reduced_speed: float
    clearance: float
    resume_after: float
    stale_after: float
    stale_margin: float
    stale_speed_floor: float
    max_growth: float
    forget_after: float


@dataclasses.dataclass(frozen=True)
class ContactConfig:
    """Power and force limiting at the palm, ISO/TS 15066 Annex A (handover.safety.contact)."""

    contact_distance: float
    permitted_force: float
    transient_factor: float
    stiffness: float
    human_mass: float
    object_mass: float


@dataclasses.dataclass(frozen=True)
class SafetyConfig:
    """What keeps the arm safe next to the person: geometry, separation, contact."""

    person: PersonConfig
    separation: SeparationConfig
    contact: ContactConfig


@dataclasses.dataclass(frozen=True)
class WatchdogConfig:
    """The motion side's perception watchdog: no fresh input -> the arm stops."""

    perception_timeout: float
    frame_timeout: float


@dataclasses.dataclass(frozen=True)
class InputsConfig:
    """What every node accepts at its boundary (handover.ros.validate); the rest is refused."""

    max_image_side: int
    focal_range: tuple[float, ...]
    max_distance: float
    max_spheres: int
    unit_tolerance: float
    joint_position_bound: float
    joint_velocity_margin: float
    time_jump: float


@dataclasses.dataclass(frozen=True)
class LivenessConfig:
    """Each node's guard, refusal lines and /liveness report (handover.ros.health)."""

    period: float
    stall_after: float
    warn_period: float


@dataclasses.dataclass(frozen=True)
class FaultsConfig:
    """Fault injection (fault_filter node, handover.faults). Test-only settings; a fault's own
    settings sit next to the others, its name in handover.faults.REGISTRY."""

    active: tuple[str, ...]
    onset_state: str
    onset_delay: float
    duration: float
    burst_hold: float
    reorder_window: int
    seed: int
    hand_margin: float
    hand_dilate: int
    saturated_depth: float
    wrong_colour_encoding: str
    wrong_depth_encoding: str
    info_scale: float
    tf_jump: tuple[float, ...]
    second_hand_offset: tuple[int, ...]
    planner_failure_rate: float
    planner_delay: float
    limit_tolerance: float
    stop_speed: float


@dataclasses.dataclass(frozen=True)
class HandConfig:
    """The fake robot PC's Franka Hand (libfranka's gripper commands, franka_gripper_node's defaults)."""

    max_width: float
    max_force: float
    default_speed: float
    epsilon_inner: float
    epsilon_outer: float
    min_effort: float
    same_width: float
    poll_period: float


@dataclasses.dataclass(frozen=True)
class RobotPcConfig:
    """The fake robot PC: franka_ros's controller, state publishers and gripper node."""

    arm_rate: float
    gripper_rate: float
    merged_rate: float
    monitor_rate: float
    goal_time: float
    goal_tolerance: float
    hand: HandConfig


@dataclasses.dataclass(frozen=True)
class Config:
    """The whole parameter tree; one attribute per top-level YAML section."""

    fsm: FsmConfig
    timer: TimerConfig
    occlusion: OcclusionConfig
    frames: FramesConfig
    camera: CameraConfig
    perception: PerceptionConfig
    motion: MotionConfig
    bench: BenchConfig
    scene: SceneConfig
    evaluation: EvaluationConfig
    safety: SafetyConfig
    watchdog: WatchdogConfig
    inputs: InputsConfig
    liveness: LivenessConfig
    faults: FaultsConfig
    robot_pc: RobotPcConfig


def _build(cls: type, data: Any, where: str) -> Any:
    """Build dataclass ``cls`` from a mapping, recursing into nested dataclasses."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    missing = names - set(data)
    if unknown:
        raise ConfigError(f"{where}: unknown keys {sorted(unknown)}")
    if missing:
        raise ConfigError(f"{where}: missing keys {sorted(missing)}")
    values = {}
    for name in names:
        hint = hints[name]
        value = data[name]
        if dataclasses.is_dataclass(hint):
            value = _build(hint, value, f"{where}.{name}")
        elif typing.get_origin(hint) is tuple and isinstance(value, list):
            value = tuple(value)
        elif hint is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[name] = value
    return cls(**values)


def from_dict(data: dict[str, Any]) -> Config:
    """Build the typed tree from a plain mapping (a YAML document or rosparam dict)."""
    return _build(Config, data, "handover")


def load(path: str | Path | None = None) -> Config:
    """Load the YAML file (the package's own by default)."""
    with open(path or default_path(), encoding="utf-8") as stream:
        return from_dict(yaml.safe_load(stream))


def with_values(cfg: Any, values: dict[str, Any]) -> Any:
    """A copy of the frozen tree ``cfg`` with the dotted keys of ``values`` replaced, e.g.
    ``with_values(cfg, {"motion.timing.command_lead": 0.1, "fsm.keep_reaching": True})``; a key
    that names no field raises ConfigError, as a misspelt YAML key does."""
    out = cfg
    for key, value in values.items():
        out = _replace(out, key.split("."), value, key)
    return out


def _replace(node: Any, path: list[str], value: Any, key: str) -> Any:
    """``node`` with the field at ``path`` set to ``value`` (the nested replaces of one key)."""
    name = path[0]
    if not dataclasses.is_dataclass(node) or name not in {f.name for f in dataclasses.fields(node)}:
        raise ConfigError(f"{key}: no field {name!r} in {type(node).__name__}")
    if len(path) > 1:
        value = _replace(getattr(node, name), path[1:], value, key)
    return dataclasses.replace(node, **{name: value})
