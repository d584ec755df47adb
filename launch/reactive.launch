<launch>
  <!-- The reactive handover graph (SPEC 2). Parameters: config/handover.yaml, loaded into /handover;
       the arguments below override single keys. -->
  <arg name="bag" default="" doc="a recorded bag to replay (with /clock and /use_sim_time); empty = live camera topics"/>
  <arg name="strategy" default="reactive" doc="reactive (replan from where the arm is) | baseline (home before every replan)"/>
  <arg name="occlusion" default="false" doc="draw the arm into the colour image and perceive on that"/>
  <arg name="mode" default="grasp" doc="grasp | keep_reaching (experiments 2 and 3: follow the hand, never grasp)"/>
  <arg name="rviz" default="false" doc="start rviz with rviz/handover.rviz"/>
  <arg name="sim" default="true" doc="true: simulated trajectory controller; false: the lab's franka_ros controller"/>

  <rosparam command="load" file="$(find handover)/config/handover.yaml" ns="handover"/>
  <param name="handover/fsm/keep_reaching" value="$(eval mode == 'keep_reaching')"/>

  <node pkg="handover" type="fsm" name="fsm" output="screen" required="true"/>
</launch>
