<launch>
  <!-- One run of the thesis experiments (issue 7): reactive.launch on a bag, plus the overrides
       the experiments need that reactive.launch has no argument for. Started by
       handover.ros.run (rosrun handover experiments); later params override the loaded YAML. -->
  <arg name="bag" doc="absolute path of the bag to replay"/>
  <arg name="strategy" default="reactive" doc="reactive | baseline"/>
  <arg name="occlusion" default="false" doc="draw the arm into the colour image"/>
  <arg name="mode" default="grasp" doc="grasp | keep_reaching"/>
  <arg name="profile" default="thesis" doc="velocity profile: fast | thesis"/>
  <arg name="rate" default="1.0" doc="bag playback rate"/>
  <arg name="reactive_thr" default="" doc="[m] override of perception.target.reactive_thr (threshold sweep); empty = the config's"/>

  <include file="$(find handover)/launch/reactive.launch">
    <arg name="bag" value="$(arg bag)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="occlusion" value="$(arg occlusion)"/>
    <arg name="mode" value="$(arg mode)"/>
    <arg name="profile" value="$(arg profile)"/>
    <arg name="rate" value="$(arg rate)"/>
  </include>
  <param if="$(eval reactive_thr != '')" name="handover/perception/target/reactive_thr" value="$(arg reactive_thr)" type="double"/>
</launch>
