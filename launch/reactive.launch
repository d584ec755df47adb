<launch>
  <!-- The reactive handover graph (SPEC 2). Parameters: config/handover.yaml, loaded into /handover;
       the arguments below override single keys. -->
  <arg name="bag" default="live" doc="a recorded bag to replay (sim: with /clock and /use_sim_time; sim:=false: on wall time, restamped to now); live (or empty) = the live camera topics"/>
  <arg name="strategy" default="reactive" doc="reactive (replan from where the arm is) | baseline (home before every replan)"/>
  <arg name="occlusion" default="false" doc="draw the arm into the colour image and perceive on that"/>
  <arg name="mode" default="grasp" doc="grasp | keep_reaching (experiments 2 and 3: follow the hand, never grasp)"/>
  <arg name="profile" default="fast" doc="velocity profile of config motion.profiles: fast | thesis (MoveIt's 0.1 scaling)"/>
  <arg name="rviz" default="false" doc="start rviz with rviz/handover.rviz"/>
  <arg name="sim" default="true" doc="true: simulated trajectory controller; false: the lab's franka_ros controller and gripper (on wall time)"/>
  <arg name="autostart" default="true" doc="send 'start' once the graph is up"/>
  <arg name="rate" default="1.0" doc="bag playback rate (the timing figures assume 1.0)"/>
  <arg name="predict" default="false" doc="pose_planner aims at the Kalman-filtered hand predicted ahead and bridges short perception gaps"/>
  <arg name="clear_view" default="$(eval strategy == 'reactive')" doc="after reaching (keep_reaching), the arm waits where the camera sees the hand; default: with the reactive strategy, not with the baseline (the thesis waits over the target). Held on stale perception it does so anyway: motion.clear_view.when_held"/>
  <arg name="reactive_thr" default="config" doc="[m] override of perception.target.reactive_thr (the threshold sweep); config (or empty) = the config's"/>
  <arg name="joint_states" default="/joint_states" doc="where the robot's joint states come from (sim:=false: franka_ros's)"/>
  <arg name="camera" default="none" doc="realsense: the realsense node reads the first RealSense attached (pyrealsense2); none: an external driver or the bag publishes the camera topics"/>
  <arg name="camera_ns" default="camera" doc="the namespace of the camera topics (realsense2_camera's camera:=), for every node below"/>
  <arg name="camera_prefix" default="/" doc="the bag's camera topics and /tf_static go out under this namespace (a filter node in between, e.g. the fault injector)"/>
  <arg name="camera_topics" default="/camera/color/image_raw /camera/aligned_depth_to_color/image_raw /camera/aligned_depth_to_color/camera_info /tf_static"
       doc="the bag topics the graph reads (the ground truth in a generated bag is for the evaluator only)"/>
  <arg name="perception_nice" default="5"
       doc="niceness of the image nodes (nice -n): under load the arm's command path (panda_motion, the controller) runs first; 0 = the same priority"/>
  <!-- Derived values, not arguments: whether a bag is played, whether the threshold is overridden. -->
  <arg name="replay" value="$(eval bag not in ('', 'live'))"/>
  <arg name="thr_override" value="$(eval reactive_thr not in ('', 'config'))"/>

  <!-- What every node's process runs with. One compute thread per node (Open3D's OpenMP,
       OpenBLAS): the nodes share the machine's cores, so a node's extra threads buy no frames,
       only the CPU they spin away waiting. glibc's malloc keeps freed image-sized buffers for
       the next frame (up to 32 MB from its heap, trimmed beyond 256 MB free): by default each
       frame's buffers (received, converted, copied, serialised) are fresh pages the kernel
       must fault in and zero. -->
  <env name="OMP_NUM_THREADS" value="1"/>
  <env name="GLIBC_TUNABLES" value="glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=268435456"/>

  <!-- The inputs, checked while roslaunch reads this file: a missing or unreadable bag, a bag
       without the camera topics, a missing MediaPipe bundle or Panda model stop roslaunch (exit
       status 1) with one line saying what to do, before any node starts. Its value lives outside
       /handover, which is the config tree (an unknown or clashing key there stops every node). -->
  <param name="handover_inputs_checked"
         command="$(eval 'rosrun handover check_inputs' + (' --bag ' + bag + ' --topics ' + camera_topics if replay else ''))"/>

  <!-- Sim time only for a bag against the simulation: a robot (and a master it shares) runs on wall time. -->
  <param name="/use_sim_time" value="$(eval replay and sim)"/>
  <rosparam command="load" file="$(find handover)/config/handover.yaml" ns="handover"/>
  <param name="handover/fsm/keep_reaching" value="$(eval mode == 'keep_reaching')"/>
  <param name="handover/motion/strategy" value="$(arg strategy)"/>
  <param name="handover/motion/profile" value="$(arg profile)"/>
  <param name="handover/perception/estimator/predict" value="$(arg predict)"/>
  <param name="handover/motion/clear_view/after_reach" value="$(arg clear_view)"/>
  <param if="$(arg thr_override)" name="handover/perception/target/reactive_thr" value="$(arg reactive_thr)" type="double"/>
  <param if="$(arg thr_override)" name="handover/motion/reactive/replan_thr" value="$(arg reactive_thr)" type="double"/>
  <param unless="$(arg sim)" name="handover/motion/robot/interface" value="franka"/>

  <!-- The robot in simulation: its model, its TF tree and its controller. On the lab's Panda
       (sim:=false) franka_control.launch sets robot_description and runs robot_state_publisher. -->
  <param if="$(arg sim)" name="robot_description" textfile="$(find example-robot-data)/robots/panda_description/urdf/panda.urdf"/>
  <node if="$(arg sim)" pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <remap from="joint_states" to="$(arg joint_states)"/>
  </node>
  <node if="$(arg sim)" pkg="handover" type="sim_controller" name="sim_controller" output="screen"/>

  <!-- The camera: a bag (against the simulation with /clock; against a robot on wall time,
       restamped to now), or a live camera (the realsense node, or an external driver) plus the
       lab's static frames (SPEC 7). -->
  <group if="$(arg replay)">
    <remap from="/camera/color/image_raw" to="$(eval camera_prefix.rstrip('/') + '/' + camera_ns + '/color/image_raw')"/>
    <remap from="/camera/aligned_depth_to_color/image_raw" to="$(eval camera_prefix.rstrip('/') + '/' + camera_ns + '/aligned_depth_to_color/image_raw')"/>
    <remap from="/camera/aligned_depth_to_color/camera_info" to="$(eval camera_prefix.rstrip('/') + '/' + camera_ns + '/aligned_depth_to_color/camera_info')"/>
    <remap from="/tf_static" to="$(eval camera_prefix.rstrip('/') + '/tf_static')"/>
    <node if="$(arg sim)" pkg="rosbag" type="play" name="player" required="true"
          args="--clock --hz 250 --wait-for-subscribers -d 1 -r $(arg rate) $(arg bag) --topics $(arg camera_topics)"/>
    <node unless="$(arg sim)" pkg="handover" type="replay_bag" name="player" required="true"
          args="--wait-for-subscribers -d 1 -r $(arg rate) $(arg bag) --topics $(arg camera_topics)"/>
  </group>
  <node unless="$(arg replay)" pkg="handover" type="static_frames" name="static_frames"/>

  <!-- The camera topics in the namespace camera_ns, for every node below. Not for the player above:
       roscpp orders a node's remaps by their spelling, and "camera/..." would override its own
       "/camera/..." (the frames would bypass a filter node at camera_prefix). -->
  <remap from="camera/color/image_raw" to="$(arg camera_ns)/color/image_raw"/>
  <remap from="camera/color/camera_info" to="$(arg camera_ns)/color/camera_info"/>
  <remap from="camera/aligned_depth_to_color/image_raw" to="$(arg camera_ns)/aligned_depth_to_color/image_raw"/>
  <remap from="camera/aligned_depth_to_color/camera_info" to="$(arg camera_ns)/aligned_depth_to_color/camera_info"/>
  <node if="$(eval camera == 'realsense' and bag in ('', 'live'))" pkg="handover" type="realsense" name="realsense" output="screen"/>

  <!-- Perception (SPEC 4, 5); a perception node that dies is restarted, the arm's watchdog holds meanwhile -->
  <node if="$(arg occlusion)" pkg="handover" type="occlusion" name="occlusion" launch-prefix="nice -n $(arg perception_nice)" output="screen"/>
  <node pkg="handover" type="mediapipe" name="mediapipe" launch-prefix="nice -n $(arg perception_nice)" output="screen" respawn="true">
    <param name="occlusion" value="$(arg occlusion)"/>
  </node>
  <node pkg="handover" type="object_extractor" name="object_extractor" launch-prefix="nice -n $(arg perception_nice)" output="screen" respawn="true">
    <param name="occlusion" value="$(arg occlusion)"/>
  </node>
  <node pkg="handover" type="bounding_box_compute" name="bounding_box_compute" launch-prefix="nice -n $(arg perception_nice)" output="screen" respawn="true"/>
  <node pkg="handover" type="pose_planner" name="pose_planner" output="screen" respawn="true"/>
  <!-- what perception made of each frame, drawn on it; works only while rviz (or anyone) watches -->
  <node pkg="handover" type="perception_overlay" name="perception_overlay" launch-prefix="nice -n $(arg perception_nice)" output="screen" respawn="true">
    <param name="occlusion" value="$(arg occlusion)"/>
  </node>

  <!-- Decision and motion -->
  <node pkg="handover" type="fsm" name="fsm" output="screen" required="true">
    <param name="autostart" value="$(arg autostart)"/>
    <rosparam param="wait_for">[mediapipe, pose_planner, panda_motion, timer]</rosparam>
    <param name="wait_timeout" value="60.0"/>
  </node>
  <node pkg="handover" type="timer" name="timer" output="screen"/>
  <node pkg="handover" type="panda_motion" name="panda_motion" output="screen">
    <remap from="joint_states" to="$(arg joint_states)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find handover)/rviz/handover.rviz"/>
</launch>
