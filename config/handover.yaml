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

frames:
  base: panda_link0                   # [frame] robot base; world = panda_link0 (SPEC 7)
  camera: camera_color_optical_frame  # [frame] colour optical frame the depth is aligned to
  marker_table: marker_table          # [frame] the desk frame of the lab
  camera_link: camera_link            # [frame] RealSense body frame
  marker_table_in_base: [0.79, -0.015, 0.0, 0.0, 0.0, 0.7071068, 0.7071068]       # [m, quaternion xyzw] marker_table in panda_link0
  camera_link_in_marker_table: [-0.4647, 0.4792, 0.6022, 0.0873, 0.2612, -0.3380, 0.9001]  # [m, quaternion xyzw] camera_link in marker_table
