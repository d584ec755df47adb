# Every parameter of the handover package. Loaded into the parameter server under /handover by
# launch/reactive.launch and read by the library through handover.config. Units in brackets.
# Each section is one typed dataclass in src/handover/config.py: a key missing here or unknown
# there stops the nodes at start-up.

fsm:
  reaching: true          # [bool] occlusion-aware FSM of Algorithm 6 (near_target -> REACHING); false = Algorithm 1
  keep_reaching: false    # [bool] experiments 2/3: target_reached -> TRACKING instead of MOVING_DOWN, no grasp

timer:
  retreat_delay: 1.0      # [s] Algorithm 7: still IDLE/NO_OBJECT this long after TRACKING was left -> moving_away_to_home
  period: 0.05            # [s] how often the retreat timer is checked (a real timer, SPEC 10)

occlusion:
  radii: [0.0562, 0.0562, 0.0472, 0.0472, 0.0472, 0.0472, 0.0413, 0.0413, 0.0413, 0.08, 0.08]  # [m] link radius at the origins of panda_link0..8, panda_hand, panda_leftfinger
  skip_pairs: [1, 5, 8]   # [index] pairs (i, i+1) of zero length (link1-link2, link5-link6, link8-hand), never drawn
  colour: [0, 0, 0]       # [RGB 0-255] colour the arm is drawn in (the original's black)
  joint_circles: true     # [bool] also fill a disc at each drawn joint so consecutive links join
  near_clip: 0.01         # [m] silhouette corners nearer than this to the image plane count as behind the camera
  match_tolerance: 0.02   # [s] joint poses stamped within this of a frame's stamp belong to that frame
  max_wait: 0.1           # [s] a frame waits at most this long for its joint poses, then passes through unchanged
  history: 60             # [messages] joint-pose messages kept for matching
  poll_period: 0.01       # [s] how often waiting frames are checked against max_wait
  warn_period: 5.0        # [s] throttle of the repeated warnings
  queue: 30               # [messages] image subscriber and publisher queues (1 s at 30 fps: nothing dropped in bursts)
  wait_offsets: [0.0, 0.0, 0.15, -0.12, 0.0, 0.15, 0.0, -0.12, 0.15, 0.0, 0.12, 0.15, -0.12, -0.12, 0.15, -0.12, 0.12, 0.15]  # [m, x y z triples in panda_link0] waiting poses tried around the target (in keep_reaching, motion.hover above it), in preference order (motion/waiting.py)

frames:
  base: panda_link0                   # [frame] robot base; world = panda_link0 (SPEC 7)
  camera: camera_color_optical_frame  # [frame] colour optical frame the depth is aligned to
  marker_table: marker_table          # [frame] the desk frame of the lab
  camera_link: camera_link            # [frame] RealSense body frame
  marker_table_in_base: [0.79, -0.015, 0.0, 0.0, 0.0, 0.7071068, 0.7071068]       # [m, quaternion xyzw] marker_table in panda_link0
  camera_link_in_marker_table: [-0.4647, 0.4792, 0.6022, 0.0873, 0.2612, -0.3380, 0.9001]  # [m, quaternion xyzw] camera_link in marker_table

camera:                     # the realsense node (camera:=realsense): a RealSense read with pyrealsense2, published as realsense2_camera with align_depth
  width: 640                # [px] colour stream width (the aligned depth takes the colour's size)
  height: 480               # [px] colour stream height
  fps: 30                   # [Hz] frame rate of both streams
  frame_timeout: 1.0        # [s] a wait for the next frame longer than this is logged (throttled) and retried

perception:
  hands:
    model_path: ""                    # [path] HandLandmarker .task bundle; empty = set-up's bundle for `landmarks` under the package folder's models/ (install space) or build/models/ (source tree)
    landmarks: full                   # [full|lite] MediaPipe's hand landmark model in set-up's bundle: lite takes about half full's CPU a frame, but tells the back of a hand from a palm less often (results/README.md "CPU of the graph")
    num_hands: 1                      # [count] hands MediaPipe looks for (SPEC 4: one)
    min_detection_confidence: 0.5     # [0..1] palm detector confidence
    min_presence_confidence: 0.5      # [0..1] hand presence confidence in tracking
    min_tracking_confidence: 0.5      # [0..1] landmark tracking confidence
    palm_landmarks: [0, 5, 9, 13, 17, 6, 10, 14, 18, 1, 2, 3]  # [index] world landmarks of the least-squares palm plane
    normal_source: fused              # [world|fused] /hand_plane per frame: world-landmark plane (SPEC 4) or that refined by the depth plane of the palm pixels
    normal_window: 3.3                # [s] palm normals of this long averaged for /hand_plane (SPEC 4's 100 frames at 30 Hz)
    lost_after: 0.66                  # [s] no offered palm for this long -> hand_lost (SPEC 4's 20 frames at 30 Hz)
    mirrored_labels: false            # [bool] MediaPipe's handedness labels are those of a mirrored (selfie) image (legacy Hands); false: of the camera's own image (this bundle)
    finger_open_ratio: 1.1            # [ratio] a finger is open when its tip is this many times as far from the wrist as its PIP joint (straight ~1.3, curled < 1)
    min_open_fingers: 3               # [count] open fingers of index..pinky an offered palm needs (pointing: 1, victory: 2)
    max_facing_angle: 65.0            # [deg] an offered palm's normal is at most this far from the direction to the camera
  extractor:
    knuckles: [9, 13]                 # [index] keypoints whose pixel midpoint is the hand position
    min_depth: 0.15                   # [m] nearer depth is sensor noise
    max_depth: 2.0                    # [m] farther depth is not a hand on the desk
    min_depth_keypoints: 8            # [count] keypoints with valid depth the hand's depth needs
    depth_split: 0.15                 # [m] sorted keypoint depths jumping by more than this are two groups: the hand and what lies behind it (a wall), not an object on the palm or the desk under it
    max_stray_keypoints: 2            # [count] keypoints outside the hand's depth group allowed (a fingertip over an edge); more: the frame is refused (the depth lags the colour)
    max_scale_ratio: 1.6              # [ratio] the hand's size from its pixels and depth against MediaPipe's metric landmarks beyond this factor (either way): the depth is not the hand's, the frame is refused
    cube_delta: 0.12                  # [m] half side of the cube around the hand reprojected to the region of interest
    topic_queue: 2                    # [messages] rospy queue per input topic: older frames are dropped, never a backlog
    sync_queue: 10                    # [messages] message_filters queue per topic: holds a frame's depth until its keypoints come (>= MediaPipe's latency x frame rate + margin; 10 = 0.33 s at 30 Hz)
    sync_slop: 0.05                   # [s] largest stamp difference message_filters pairs
  segment:
    method: depth                     # [depth|yolo] segmenter; yolo needs ultralytics and yolo_weights
    palm_keypoints: [0, 1, 5, 9, 13, 17]  # [index] keypoints whose depth locates the palm surface
    palm_quantile: 0.25               # [0..1] quantile of their heights taken as the palm (the object raises the others)
    palm_plane_threshold: 0.004       # [m] RANSAC inlier distance of the palm plane fitted in depth
    palm_plane_iterations: 300        # [count] RANSAC iterations of that fit (at most: Open3D stops once it is likely done)
    palm_plane_min_inliers: 60        # [count] fewer inliers: fall back to the MediaPipe normal
    palm_plane_max_points: 1500       # [count] palm points subsampled for the fit (speed)
    palm_plane_max_angle: 45.0        # [deg] depth plane further than this from the prior normal is rejected (MediaPipe's world normal is ~26 deg off on the scene's warped photos)
    palm_plane_rounds: 3              # [count] RANSAC fits at most: again on the points below the last plane while there are palm_plane_min_inliers of them (the palm is the lowest surface)
    palm_plane_lower_share: 0.5       # [0..1] a lower plane replaces the last only when it holds this share of its inliers (a real palm is curved)
    object_margin: 0.006              # [m] height above the palm plane from which a point is object
    finger_keypoints: [3, 4, 7, 8, 11, 12, 15, 16, 19, 20]  # [index] distal finger joints and tips masked out as hand
    finger_radius: 0.009              # [m] half width of a finger in the hand mask
    finger_height: 0.012              # [m] inside the finger mask, higher than this above the palm is object lying on the fingers, not finger
    outline_margin: 0.03              # [m] the palm outline (hull of palm_keypoints) grown by this ...
    outline_share: 0.5                # [0..1] ... holds at least this share of a connected part of the mask, or the part is not on the palm
    max_view_angle: 70.0              # [deg] a palm normal further than this from the line of sight to the camera (facing away, or edge on) holds no visible object
    yolo_weights: ""                  # [path] local YOLOv8-seg weights; empty = depth segmenter only
    yolo_confidence: 0.15             # [0..1] YOLO mask confidence (the original's)
    yolo_max_keypoint_share: 0.5      # [0..1] a YOLO mask covering more of the hand keypoints than this is the hand
    yolo_excluded_classes: [person, chair, bed, dining table, laptop]  # [names] YOLO classes never taken as the object
  box:
    voxel: 0.002                      # [m] voxel size of the downsampled object cloud (done before the outlier test, for speed)
    outlier_neighbours: 20            # [count] radius outlier removal: neighbouring voxels needed (the thesis's 100 raw points at ~1 mm pitch) ...
    outlier_radius: 0.01              # [m] ... within this radius
    min_points: 10                    # [count] fewer object points give no box
    score_period: 0.0333              # [s] the alphas below weigh a frame this long after the last (SPEC 4's 30 Hz); a frame dt after weighs 1 - (1 - alpha)^(dt / score_period)
    fast_alpha: 0.9                   # [0..1] weight of the new volume in the fast average of the score, per score_period
    slow_alpha: 0.15                  # [0..1] weight of the new volume in the slow average of the score, per score_period
    centre_alpha: 0.3                 # [0..1] weight of the new centre in its running average, per score_period
    centre_gain: 15.0                 # [1/m] score divisor slope: 1 + gain * centre distance from its average
  target:
    lift: 0.06                        # [m] target raised above the box centre (along panda_link0 z)
    top_down: [1.0, 0.0, 0.0, 0.0]    # [quaternion xyzw] fixed panda_hand_tcp orientation in panda_link0 for square objects
    square_ratio: 1.7                 # [ratio] long/short side up to which the object counts as square (fixed orientation)
    small_side: 0.05                  # [m] both sides below this: square too
    min_down_projection: 0.7          # [cos] approach axis must point down at least this much (z-projection check)
    reactive_thr: 0.03                # [m] Algorithm 2: box centre moved this far from the last target -> hand_moved
    object_seen_score: 0.8            # [0..1] score above which object_seen is sent
    object_lost_score: 0.5            # [0..1] score below which object_lost is sent
    tf_timeout: 0.05                  # [s] how long pose_planner waits for the box's frame -> panda_link0 transform
    workspace:                        # a target outside is not published (target_unreachable): where a top-down grasp of the Panda goes
      reach_centre_height: 0.10       # [m] centre of the sphere a top-down TCP reaches, above panda_link0 (the shoulder, 0.333, less the wrist's height over the TCP)
      max_reach: 0.82                 # [m] radius of that sphere (the IK reaches no top-down target beyond it)
      min_radius: 0.20                # [m] smallest horizontal distance of the target from panda_link0's z axis (nearer, the arm's own base is in the way)
      min_height: 0.03                # [m] lowest target height above the desk top (motion.collision.desk_top)
  estimator:                          # constant-velocity Kalman filter on the box centre in panda_link0 (perception/estimator.py)
    predict: false                    # [bool] pose_planner aims at the filtered centre predicted `lead` ahead and bridges gaps; false = the thesis's behaviour
    measurement_noise: 0.003          # [m] std of one box-centre measurement, per axis
    acceleration_psd: 0.05            # [m^2/s^3] spectral density of the white acceleration driving the hand: higher follows starts and stops sooner, smooths less
    initial_velocity: 0.3             # [m/s] std of the velocity when the filter (re)starts
    gate: 16.27                       # [chi^2, 3 dof] squared Mahalanobis distance of a box beyond which it is an outlier (16.27: 0.1 % of true boxes)
    max_outliers: 4                   # [count] consecutive outliers after which the filter restarts at the box (the hand really jumped)
    motion_gate: 11.34                # [chi^2, 3 dof] squared Mahalanobis norm of the velocity above which the hand counts as moving and is extrapolated (11.34: 1 % of still hands)
    gap_horizon: 1.0                  # [s] perception gaps up to this long (from the last accepted box) are bridged by prediction; longer: lost
    max_coast: 0.5                    # [s] motion is extrapolated at most this far past the last accepted box; beyond, the estimate holds still
    lead: 0.3                         # [s] the target is the centre predicted this far ahead of now (the arm's time to get there)
    gap_after: 0.15                   # [s] no box for this long: pose_planner's timer publishes from the prediction (above the chain's latency)
    period: 0.05                      # [s] how often pose_planner's timer checks for a gap
    model: min_jerk                   # [cv|min_jerk] how a moving hand is extrapolated: constant velocity, or a minimum-jerk fit of the current movement (stops where the move ends)
    fit_lookback: 0.4                 # [s] min_jerk: boxes this long before the hand counts as moving belong to the movement (its onset is detected late)
    fit_durations: [0.3, 3.0]         # [s] min_jerk: shortest and longest movement fitted (searched in 0.05 s steps)
    fit_trust: 0.6                    # [fraction] min_jerk: until the fit says this much of the movement is done its end is not believed and the filtered centre is held (no lead)
  no_frame_warn: 5.0                  # [s] a perception node warns this often while no frame has come on a camera topic for this long
  event_repeat: 1.0                   # [s] a one-shot event (hand_seen, object_seen, ...) is sent again this often while the FSM's state stays (one sent while the FSM connects is lost)

motion:
  strategy: reactive          # [reactive|baseline] Algorithms 3/4/8/9 (replan from where the arm is) or 10-13 (home first)
  profile: fast               # [thesis|fast] which entry of `profiles` scales the limits below
  profiles:
    thesis:                   # MoveIt's default 0.1, which the original ran by accident (SPEC 10): for comparison only
      velocity_scaling: 0.1       # [fraction] of velocity_limits
      acceleration_scaling: 0.1   # [fraction] of acceleration_limits
    fast:                     # default: about 0.5 m/s at the hand over the workspace, inside the 0.5-1 m/s people accept near them, and 4x the thesis's reactivity
      velocity_scaling: 0.4       # [fraction] of velocity_limits
      acceleration_scaling: 0.4   # [fraction] of acceleration_limits (a stop from full scaled speed takes < 0.3 s; the ramps into and out of the zone's 0.25 m/s are shorter than at 0.3)
  velocity_limits: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]   # [rad/s] Panda joints 1-7 (SPEC 8)
  acceleration_limits: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]     # [rad/s^2] Panda joints 1-7 (SPEC 8)
  home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]                 # [rad] home joint pose (SPEC 7)
  tcp_frame: panda_hand_tcp   # [frame] the point that must reach the target (0.1034 m beyond the flange)
  near_target: 0.07           # [m] TCP-target distance below which near_target is sent (-> REACHING)
  target_reached: 0.01        # [m] TCP-target Euclidean distance below which target_reached is sent
  hover: 0.04                 # [m] keep_reaching: the arm waits this far straight above each target (no grasp follows: the open fingers stay clear of the palm, and of a hand moving on into them); grasp mode ignores it
  home_tolerance: 0.01        # [rad] every joint this close to home (and the trajectory over) counts as home
  follow_tolerance: 0.15      # [rad] a joint this far from the commanded state: the controller is not playing the command (refused it, stopped), so the motion is planned again from the joint states
  joint_state_timeout: 0.2    # [s] joint states older than this stop the arm and block planning (watchdog)
  joint_state_gap: 0.04       # [s] a longer step between two ticks counts only this much toward that timeout: the clock or this node stalled, not the controller (2 tick periods)
  tick_rate: 50.0             # [Hz] how often distances to the target and the watchdog are checked
  failure_period: 1.0         # [s] a target that cannot be planned to sends motion_failed at most this often
  joint_history: 2.0          # [s] joint states kept to interpolate the arm at a camera frame's stamp (/joint_poses)
  tf_timeout: 0.05            # [s] longest wait for a transform (target frame, camera frame)
  start_after_end: true       # [bool] publish `start` after `end` (MOVING_DOWN -> IDLE) so the next cycle begins by itself
  command_topic: /position_joint_trajectory_controller/command  # [topic] JointTrajectory commands (franka_ros's controller name)
  ik:
    max_iterations: 200       # [count] damped least-squares iterations per attempt
    position_tolerance: 0.0005  # [m] TCP position error accepted
    rotation_tolerance: 0.005   # [rad] TCP orientation error accepted
    damping: 0.001            # [-] DLS damping (lambda^2)
    max_step: 0.3             # [rad] largest joint change per iteration
    restarts: 8               # [count] random restarts when the seed from the current joints fails
    seed: 7                   # [-] random seed of the restarts (reproducible plans)
  collision:
    margin: 0.01              # [m] every obstacle and self pair is inflated by this when planning
    desk_top: 0.0             # [m] desk surface height in panda_link0 (marker_table is at z = 0, SPEC 7)
    desk_center: [0.6, 0.0]   # [m] desk centre x, y in panda_link0
    desk_size: [1.6, 1.6, 0.05]  # [m] desk box size x, y, thickness (its top face at desk_top)
    desk_exempt_links: [panda_link0, panda_link1]  # [link] links that stand on the desk and never count as touching it
    keepout_radius: 0.06      # [m] radius of the cylinder around the person's hand (target xy)
    keepout_margin: 0.06      # [m] the keep-out cylinder's top is this far below the target height (= perception.target.lift: at the object's centre; 0.04 left a 25-degree tilted grasp's open finger inside it, no IK at mark A)
    keepout_depth: 0.5        # [m] how far the keep-out cylinder reaches down from its top
    recheck_step: 0.002       # [m] largest point displacement between the states the safety re-check tests
  planner:
    resolution: 0.02          # [rad] joint-space step at which a motion is collision-checked (with the margin)
    timeout: 0.2              # [s] RRTConnect time budget
    range: 0.5                # [rad] RRTConnect extension step
    max_segment: 0.15         # [rad] waypoints are densified to this before the spline so it stays near the checked path
    seed: 11                  # [-] OMPL random seed (reproducible plans)
  timing:
    gridpoints: 40            # [count] TOPP-RA grid points per path (more: closer to the limits, slower)
    sample_period: 0.02       # [s] spacing of the JointTrajectory points sent
    stop_min_speed: 0.001     # [rad/s] joint speeds below this count as standing still (no stop segment)
    rescale_rounds: 4         # [count] uniform slow-downs tried when TOPP-RA's samples break a limit between its grid points
    rescale_margin: 0.002     # [fraction] extra slow-down per rescaling, so that resampling cannot land a hair over the limit
    command_lead: 0.06        # [s] a command starts this far after it is computed, from the commanded state then (covers planning + transport)
    lead_margin: 1.5          # [-] when a plan takes longer than command_lead, the next commands lead by this times its duration
  gripper:
    open_width: 0.04          # [m] finger opening (each finger) before a grasp
    closed_width: 0.0         # [m] finger opening commanded to close the hand
    close_time: 1.0           # [s] time allowed for the hand to close before going home; sooner once the fingers hold the object (franka: the grasp action says so; sim: the fingers are at the grasp width)
    speed: 0.05               # [m/s] finger speed (the sim controller animates the fingers with it; franka's grasp_speed is the width's, twice it)
    arrive_tolerance: 0.0005  # [m] sim: fingers this close to the grasp's finger position hold the object (the simulation has no object to stop them)
    topic: /panda_motion/gripper_width  # [topic] std_msgs/Float64 finger width command to the simulated controller (motion.robot.interface sim)
  sim:
    rate: 125.0               # [Hz] /joint_states rate of the simulated controller (>= 100 Hz)
    start_tolerance: 0.05     # [rad] a new trajectory whose first point is this far from the current state is refused
    limit_tolerance: 0.01     # [fraction] a command beyond (1 + this) x the Panda's velocity or acceleration limits is refused
  robot:                      # how panda_motion talks to the robot (ros/robot_link.py)
    interface: sim            # [sim|franka] sim: command topic + std_msgs/Float64 finger width (sim_controller); franka: franka_ros's controller and gripper (launch sim:=false)
    arm: auto                 # [auto|action|topic] franka: follow_joint_trajectory where its server answers (auto, action), else the controller's command topic
    gripper: franka_gripper   # [franka_gripper|gripper_action] franka: franka_gripper's move/grasp actions, or its control_msgs/GripperCommand action
    server_timeout: 5.0       # [s] franka: no controller or gripper server answering this long after start-up -> warning + robot_unavailable, no motion
    action_grace: 1.0         # [s] franka, arm auto: the command topic is taken only when follow_joint_trajectory has not answered this long after the topic's subscriber appeared
    grasp_force: 20.0         # [N] franka: grasp force (gripper_action: max_effort)
    grasp_speed: 0.1          # [m/s] franka: finger speed of move and grasp
    epsilon_inner: 0.02       # [m] franka: the grasp succeeds with the fingers up to this much closer than the box's width across them: the perceived box is wider than the object (a 2.5 cm block measured 3.1-3.7 cm across the fingers in test_two_hosts), and an empty grasp still closes below it
    epsilon_outer: 0.01       # [m] franka: ... or up to this much wider
    heartbeat_rate: 20.0      # [Hz] std_msgs/Header on handover/heartbeat, which franka_guard on the robot PC watches
    clock_tolerance: 0.02     # [s] franka: the robot's joint-state stamps this far from the local clock (smallest stamp-to-arrival delay) -> clock_offset
    clock_window: 1.0         # [s] joint states arrived this long back whose smallest delay is the offset (a backlog delivered at once is no verdict)
  clear_view:                 # wait where the camera sees the hand (motion/waiting.py; candidates: occlusion.wait_offsets)
    after_reach: true         # [bool] after target_reached in keep_reaching, move to the standoff hiding the fewest hand pixels (launch: the reactive strategy's default; the baseline keeps the thesis's wait over the target)
    when_held: true           # [bool] once a hold on stale perception has braked, move to that standoff (the arm may be what hides the hand)
    grow: 15                  # [px] the hand's pixels: its last keypoints' convex hull grown by this
    min_gain: 400             # [px] a standoff is taken only when it hides at least this many hand pixels fewer than staying
  reactive:                   # the proposed strategy (Algorithms 3, 8, 9; motion/strategies.py)
    replan_thr: 0.03          # [m] a target this far from the one the arm took, before MOVING is back, is a new one (keep equal to perception.target.reactive_thr)
    yield_grasp: true         # [bool] until the fingers hold the object, a target this replan_thr from the one taken, in REACHING or MOVING_DOWN, gives the descent or the closing up: hand_moved, the hand opens, the arm replans from where it is
    yield_lift: 0.06          # [m] grasp mode: a grasp given up goes to the new target through a point this far straight above where the tool was (in one trajectory), so the hand leaving from under the open fingers does not sweep them; 0 = straight to the target
  baseline:                   # the baseline strategy (Algorithms 10-13; motion/strategies.py)
    replan_thr: 0.1           # [m] Algorithm 11: target moved this far from the one being reached while MOVING -> hand_moved

bench:                      # the planning benchmark (bench_planning); the motion node never reads it
  targets: 200              # [count] targets from home in the planning benchmark
  replans: 200              # [count] replans from mid-trajectory states
  workspace_min: [0.35, -0.30, 0.10]  # [m] handover workspace box (grasp targets) in panda_link0, lower corner
  workspace_max: [0.65, 0.30, 0.40]   # [m] upper corner
  max_yaw: 1.57             # [rad] largest rotation of the top-down grasp about the vertical
  replan_offset_min: 0.03   # [m] smallest target displacement of a replan
  replan_offset_max: 0.15   # [m] largest target displacement of a replan
  seed: 5                   # [-] random seed of the benchmark targets

scene:
  rate: 30.0                # [Hz] frame rate of the generated camera streams
  camera:                   # pinhole intrinsics of the colour (= aligned depth) camera, handover.camera.Intrinsics
    width: 640              # [px] image width (D415 colour at 640x480)
    height: 480             # [px] image height
    fx: 615.4               # [px] focal length x of a D415 colour camera at 640x480
    fy: 615.7               # [px] focal length y
    cx: 320.6               # [px] principal point x
    cy: 240.3               # [px] principal point y
  desk_height: 0.0          # [m] desk top height in panda_link0 (the desk the camera of SPEC 7 looks at)
  desk_colour: [168, 142, 112]  # [RGB 0-255] mean colour of the desk top
  desk_grain: 14.0          # [RGB 0-255] amplitude of the seeded wood-grain texture
  tape_colour: [222, 214, 180]  # [RGB 0-255] masking tape of the cross marks
  tape_width: 0.025         # [m] width of the tape strips
  tape_long: 0.16           # [m] length of the long arm of a cross (the hand direction)
  tape_short: 0.09          # [m] length of the short arm
  marks:                    # [m, m, deg] x, y in panda_link0 and finger direction (yaw about z) of each cross
    A: [0.62, 0.20, 200.0]
    B: [0.50, 0.06, 170.0]
    C: [0.62, -0.10, 150.0]
    D: [0.74, 0.04, 180.0]
  trajectories:             # [marks] visiting order of each thesis trajectory (SPEC 9)
    N: DACB
    Z: CDBA
    C: CDAB
    L: DB                   # the lunge (not in the thesis): rests at D, then moves 24 cm toward the arm to B (see lunge)
  lunge:                    # trajectory L: the hand moves toward the arm while the arm approaches it
    dwell: 1.5              # [s] at the first mark before the lunge (the fast profile sets off at ~0.5 s and takes ~2 s to arrive)
    speed: 0.5              # [m/s] mean hand speed of the lunge (minimum-jerk: peak 1.875x, a person reaching out)
  profiles:                 # [s, s, m] time at the first mark, at the others, and slow drift amplitude there
    fluid: {first_dwell: 10.0, dwell: 9.0, sway: 0.015}
    rest15: {first_dwell: 15.0, dwell: 15.0, sway: 0.002}
    rest10: {first_dwell: 15.0, dwell: 10.0, sway: 0.002}
    rest5: {first_dwell: 15.0, dwell: 5.0, sway: 0.002}
  objects:                  # [box|cylinder|sphere, m, RGB 0-255] solid, extents (across palm, along fingers, up), colour
    marker: {shape: cylinder, size: [0.13, 0.019, 0.019], colour: [40, 70, 190]}
    jenga: {shape: box, size: [0.074, 0.025, 0.015], colour: [214, 178, 126]}
    ball: {shape: sphere, size: [0.04, 0.04, 0.04], colour: [250, 130, 30]}
  depth:
    noise: 0.0024           # [1/m] depth error sigma = noise * z^2 (D415: ~2.4 mm at 1 m)
    min_range: 0.3          # [m] nearer pixels read 0 (D415 minimum range)
    max_range: 3.0          # [m] farther pixels read 0
    edge_jump: 0.008        # [m] a depth step larger than this between neighbours is an edge
    edge_width: 2           # [px] half width of the band along edges where pixels may drop out
    edge_dropout: 0.6       # [0-1] probability that a pixel of that band reads 0
    speckle_rate: 0.0008    # [0-1] per-pixel rate of missing-depth speckle seeds
    speckle_size: 3         # [px] side of one speckle
  transition_speed: 0.35    # [m/s] mean hand speed between marks (minimum-jerk, peak 1.875x)
  sway_period: 4.0          # [s] period of the slow drift while the hand is at a mark
  rest_speed: 0.05          # [m/s] below this hand speed the ground truth says resting
  palm_height: 0.08         # [m] palm centre above the desk
  palm_tilt: 25.0           # [deg] palm normal tilted from vertical toward the camera (the hand is shown to it)
  hand_length: 0.19         # [m] wrist to middle fingertip (sets the scale of the palm photo)
  object_offset: 0.02       # [m] object centre from the knuckle midpoint toward the wrist
  compression: lz4          # [none|bz2|lz4] rosbag chunk compression
  start_time: 1700000000.0  # [s] ROS time stamp of the first frame of every bag (reproducible bags)
  catalogue_profiles: [fluid, rest15, rest10]  # [profiles] made by make_scene_bag --all (x 3 trajectories x 3 objects)

evaluation:
  bag_dir: build/bags/catalogue     # [path] generated bags the experiments use (relative to the package root unless absolute)
  run_dir: build/runs               # [path] one RunRecord JSON per run, for resuming (relative to the package root)
  results_dir: results              # [path] experiments.json, experiments.md and plots (relative to the package root)
  bag_seed: 1                       # [-] scene seed of the catalogue bags
  startup_timeout: 120.0            # [s wall] the graph must publish /state within this after roslaunch starts
  end_margin: 5.0                   # [s sim] recording stops this long after the bag's last message; a launch that exits later than this before it counts as cut short (the recorder's clock lags under load)
  run_timeout_factor: 3.0           # [x] a run is abandoned after this many times the bag's playing time (wall)
  shutdown_timeout: 20.0            # [s wall] wait for roslaunch to exit after SIGINT before it is killed
  tcp_period: 0.04                  # [s sim] gripper TCP recorded at most this often
  reach_xy: 0.02                    # [m] horizontal TCP-object distance under which the hand's pose counts as reached
  reach_z_max: 0.12                 # [m] ... with the TCP at most this far above the object centre (target lift 0.06, plus motion.hover 0.04 in keep_reaching)
  observe_xy: 0.05                  # [m] a trajectory whose last TCP lies this close (horizontally) to the object heads toward it
  planning_window: 1.0              # [s wall] a trajectory sent this soon after a target counts as planned for that target
  handover_timeout: 30.0            # [s sim] a handover not ended this long after its hand_seen is a timeout (HandoverSim's outcomes; the thesis profile's total is ~15 s)
  thresholds: [0.015, 0.03, 0.05, 0.07]  # [m] reactive_thr values of the threshold sweep (thesis tables 3.1-3.3)
  plot_dpi: 150                     # [dpi] resolution of the PNG plots
  experiments:                      # [profile, mode] bags and FSM mode of each thesis experiment (chapter 4.2)
    sweep: {scene: fluid, mode: grasp}           # 3.6: threshold tuning on the fluid bags
    exp1: {scene: fluid, mode: grasp}            # 4.2.1: follow fluid motion, grasp at the end; counts observed poses
    exp2: {scene: rest15, mode: keep_reaching}   # 4.2.2: 15 s per pose, no grasp; counts reached poses
    exp3: {scene: rest10, mode: keep_reaching}   # 4.2.3: 15 s then 10 s per pose, no grasp; counts reached poses
    exp4: {scene: rest5, mode: keep_reaching}    # not in the thesis: 15 s then 5 s per pose, no grasp; counts reached poses

safety:                     # separation monitoring and contact limits near the person (src/handover/safety; figures: README "Safe next to a person")
  person:                   # the person's geometry from the 21 hand keypoints in 3D (safety/person.py hand_spheres)
    palm_ratio: 0.75        # [x knuckle spacing] radius of the palm's spheres (wrist-knuckle fans, knuckle line): half a palm's thickness, ~1.5 cm for a 2 cm knuckle spacing
    finger_ratio: 0.5       # [x knuckle spacing] radius of the fingers' spheres: half a finger's width (~1 cm)
    forearm_length: 0.25    # [m] the forearm's chain of spheres from the wrist toward the elbow (a forearm is 0.25-0.30 m to the elbow)
    forearm_radius: 0.045   # [m] radius of the forearm's spheres (half a forearm's width at the wrist end and beyond)
    forearm_halfwidth: 0.08 # [m] half-width, at the wrist's depth, of the image strip searched for the forearm beyond the wrist (away from the middle knuckle); wide enough for a bent wrist, and a flat background filling it is not elongated
    forearm_rows: 40        # [count] depth samples along the strip, from the wrist out to forearm_length at the wrist's depth (~6 mm apart: a forearm sloping up to ~60 deg away from the camera steps less than forearm_depth_step between them) ...
    forearm_columns: 15     # [count] ... and across it
    forearm_depth_step: 0.03  # [m] largest depth change between neighbouring samples on the forearm's surface: the forearm is what the wrist reaches through such steps, the background behind it (a wall, the desk under a raised hand) lies a bigger step away
    forearm_min_points: 60  # [count] fewer forearm samples (of the rows x columns): not seen
    forearm_min_extent: 0.08  # [m] the samples must reach this far from the wrist along their axis: a wrist stub is no forearm
    forearm_min_elongation: 2.0  # [ratio] first to second singular value of the samples: a limb is long and thin, a surface filling the strip is not
    forearm_max_bend: 75.0  # [deg] largest angle between the forearm and the knuckle-to-wrist direction (a wrist bends up to ~70-80 deg)
    forearm_max_turn: 30.0  # [deg] the second look along the forearm found (its strip centred on it) replaces the first when its axis turns this much at most; more, it took in something else (the body behind)
    sensing_uncertainty: 0.02  # [m] Z_d of ISO/TS 15066 5.5.4, added to every radius: keypoint depth (D415 2.4 mm at 1 m) + MediaPipe landmark error (~1 cm) + camera calibration (~1 cm)
    velocity_window: 0.2    # [s] the hand's velocity is the slope of its palm centres over this long (perception/person.py), back to the centre before when frames were dropped ...
    velocity_max_gap: 0.5   # [s] ... up to this long: a lunge the loaded chain sees in two frames 0.23 s apart keeps its speed; a longer gap between seen hands restarts it at 0 (unknown)
  separation:               # speed and separation monitoring, ISO/TS 15066 5.5.4 (ISO 10218-2:2025): S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z_d + Z_r, S_s each capsule's braking distance, Z_d in the spheres' radii
    enabled: true           # [bool] the motion policy consults the monitor every tick (false: the arm moves as without one, for comparison)
    human_speed: 1.6        # [m/s] v_h where the hand's own speed does not count: ISO 13855 walking/arm speed 1.6 m/s
    reaction_time: 0.36     # [s] T_r: camera frame to the stop command: the person geometry's age on arrival (p95 0.11-0.12 s in experiments 1-3, the report's sensing column) + a motion tick (0.02) + command_lead (0.06) is 0.19-0.20 s; 0.36 s leaves room for a loaded machine (results/README.md: up to 0.61 s beside two busy loops)
    stop_time: 0.39         # [s] T_s, an upper bound: stop_trajectory from the fast profile's top joint speeds takes max_i v_i / a_i = 0.87 / 3.0 = 0.29 s (python3 scripts/bench_safety.py: stop_time_max); 0.39 s is that stop at the former acceleration_scaling 0.3, kept as margin. S_s is each capsule's own braking displacement from its joint speeds (safety/arm.py)
    intrusion: 0.0          # [m] C: ISO 13855's reach through a detection plane; 0 because the tracked geometry is the hand itself (its fingers are spheres), not a plane it reaches through
    robot_uncertainty: 0.01 # [m] Z_r: the arm's position error at the link surfaces (joint encoders ~1e-4 rad x 1 m, the capsules bound the meshes outward) and the joint state's age at 30 Hz x 0.25 m/s
    reduced_speed: 0.25     # [m/s] the tool's speed limit inside the handover zone: ISO 10218-1 reduced speed, 250 mm/s at the TCP
    clearance: 0.01         # [m] any link but the gripper's this near the hand's spheres (grown by Z_d) -> protective stop; a top-down grasp leaves panda_link7 1.9-3.3 cm from them (python3 scripts/bench_safety.py: grasp_gap_min_m)
    resume_after: 0.5       # [s] a stop (or a stricter zone) is left only after its reasons have been clear this long
    stale_after: 0.2        # [s] a geometry older than this (the arm covers the hand) is held grown by stale_margin ...
    stale_margin: 0.005     # [m] ... plus the last hand speed above stale_speed_floor x its age (a hand hidden at rest stays put: the arm goes on to it and grasps; the scenes' rest sway is 2 mm) ...
    stale_speed_floor: 0.05 # [m/s] ... measured hand speeds up to this count as rest (the palm velocity's noise; the hidden grasp has 1.9 cm to spare at panda_link7) ...
    max_growth: 0.15        # [m] ... capped at this
    forget_after: 1.0       # [s] a geometry this old is dropped: the reduced zone, as before any person is seen (the tool at reduced_speed, below the permitted contact speed); held for good, a hand that moved on while the arm hid it kept the arm stopped where it still hid it (exp2 with occlusion: 15 s stops)
  contact:                  # power and force limiting for the last centimetres, ISO/TS 15066 Annex A (hand/fingers)
    contact_distance: 0.2   # [m] the gripper this near the hand's spheres is in the contact zone: the tool at min(reduced_speed, permitted contact speed), only contact faster than that a stop reason; above the gripper's S_p descending at reduced_speed onto a resting hand, 0.11 m (python3 scripts/bench_safety.py: s_p_reduced_approach_m)
    permitted_force: 140.0  # [N] Annex A Table A.2, hand and fingers: maximum permissible quasi-static force 140 N
    transient_factor: 1.0   # [x] Table A.2 allows 2 x for a transient contact; 1 because the palm 8 cm above the desk can be pressed against it (quasi-static)
    stiffness: 75000.0      # [N/m] Annex A.3 body model, hand and fingers: effective spring constant k = 75 N/mm
    human_mass: 0.6         # [kg] Annex A.3 body model, hand and fingers: effective mass m_H = 0.6 kg
    object_mass: 0.1        # [kg] m_L: the object in the gripper (the thesis objects weigh 10-60 g; a margin for heavier ones)

watchdog:
  perception_timeout: 0.5   # [s] no /3d_object_bb (or target) this long while MOVING -> the arm stops (motion policy)
  frame_timeout: 0.5        # [s] no colour frame this long while MOVING or REACHING -> the arm stops

inputs:                     # what every node accepts at its boundary (ros/validate.py); anything else is refused with one throttled warning
  max_image_side: 4096      # [px] largest image (and camera_info) width or height accepted
  focal_range: [50.0, 20000.0]  # [px] fx and fy accepted in camera_info (a D415 at 640x480: 615)
  max_distance: 20.0        # [m] a pose, point or box size farther than this from its frame's origin is refused (the lab is a few metres)
  max_spheres: 1000         # [-] a person geometry with more spheres than this is refused (a hand and its forearm are ~100; the separation monitor's tick grows with the count)
  unit_tolerance: 0.01      # [-] a quaternion or a unit direction (/hand_plane) whose norm is further than this from 1 is refused
  joint_position_bound: 6.2832  # [rad] a joint position beyond this either way is refused (no Panda joint turns a full turn)
  joint_velocity_margin: 0.5    # [fraction] a joint velocity beyond (1 + this) x motion.velocity_limits is refused
  time_jump: 1.0            # [s] a stamp this far ahead of the node's clock is refused; one this far behind the node's newest restarts its history (a bag restarted)

liveness:                   # each node's guard, refusals and own report on /liveness (ros/health.py)
  period: 1.0               # [s wall] how often each node publishes its counts (received, answered, refused, errors, published)
  stall_after: 3.0          # [s wall] a node that receives messages but answers none for this long reports itself stalled, with one warning
  warn_period: 2.0          # [s] a node logs each kind of refusal, or a callback's error with its traceback, at most this often

faults:                     # fault injection for tests only (fault_filter node, handover.faults); the defaults inject nothing
  active: []                # [names] faults the filter injects: dropout burst reorder depth_nan depth_zero depth_saturated encoding info_size tf_jump tf_gap second_hand hand_leaves
  onset_state: MOVING       # [state] the faults begin when /state first becomes this; empty = at the first frame
  onset_delay: 0.3          # [s] ... this long after that
  duration: 1.0             # [s] how long each fault lasts (a drop-out: 0.2-3 s)
  burst_hold: 0.5           # [s] burst: frames held back this long, then sent at once
  reorder_window: 4         # [frames] reorder: frames shuffled within windows of this many
  seed: 8                   # [-] random seed of the reordering and of the planner failures
  hand_margin: 0.02         # [m] pixels this much nearer than the desk plane (at 1 m; x distance^2 beyond) are the hand (and object) region
  hand_dilate: 7            # [px] the hand region grown by this (MediaPipe must not see a hand's outline)
  saturated_depth: 65.535   # [m] depth_saturated: the value written over the hand (16UC1 65535 mm)
  wrong_colour_encoding: yuv422  # [encoding] encoding: label the colour image with this
  wrong_depth_encoding: 8UC1     # [encoding] encoding: label the depth image with this
  info_scale: 0.5           # [x] info_size: camera_info width, height and K scaled by this (images unchanged)
  tf_jump: [0.0, 0.1, 0.0]  # [m] tf_jump: the camera_link transform moved by this (in marker_table)
  second_hand_offset: [-220, 40]  # [px] second_hand: the hand region copied this far (u, v) into the image
  planner_failure_rate: 0.0 # [0..1] TEST ONLY: share of plans the motion node fails on purpose (0 = never)
  planner_delay: 0.0        # [s] TEST ONLY: extra time every plan takes (a planner timing out)
  limit_tolerance: 0.02     # [fraction] command checker: a command beyond (1 + this) x a limit violates it
  stop_speed: 0.01          # [rad/s] every joint slower than this counts as stopped (stop-time figures)

robot_pc:                   # the fake robot PC (fake_robot_pc.launch): franka_ros's interfaces, with franka's defaults
  arm_rate: 30.0            # [Hz] /franka_state_controller/joint_states, the arm only (franka_state_controller's publish_rate)
  gripper_rate: 30.0        # [Hz] /franka_gripper/joint_states, the fingers (franka_gripper_node's publish_rate)
  merged_rate: 30.0         # [Hz] /joint_states, both merged (franka_control.launch's joint_state_publisher rate)
  monitor_rate: 20.0        # [Hz] follow_joint_trajectory goals are checked and fed back this often (action_monitor_rate)
  goal_time: 0.5            # [s] a goal still outside goal_tolerance this long after its end aborts (franka's constraints.goal_time)
  goal_tolerance: 0.05      # [rad] every joint this close to the goal's end counts as there (franka's constraints.<joint>.goal)
  hand:                     # the Franka Hand as libfranka drives it
    max_width: 0.08         # [m] full opening between the fingers (what homing measures)
    max_force: 140.0        # [N] largest grasp force the hand accepts
    default_speed: 0.1      # [m/s] gripper_action moves and grasps at this (franka_gripper_node's default_speed)
    epsilon_inner: 0.005    # [m] gripper_action's grasp tolerance below the width (default_grasp_epsilon.inner)
    epsilon_outer: 0.005    # [m] ... and above it (default_grasp_epsilon.outer)
    min_effort: 0.0001      # [N] gripper_action grasps when max_effort is above this, else moves (kMinimumGraspForce)
    same_width: 0.0001      # [m] gripper_action: a width this close to the current one succeeds without moving (kSamePositionThreshold)
    poll_period: 0.01       # [s] a running gripper action checks this often whether it is over or stopped
