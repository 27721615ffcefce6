<launch>
  <!-- The simulated station for hand-eye calibration (scripts/calibrate_station SCENE): robot_sim (the JACO2,
       owner of the sim clock, takes joint goals on robot/joint_goal) and sim_camera with the calibration tag
       board (tag36h11 ids 100-103) carried by the EE. No tool, no human, no perception. For the tracker
       calibration (scripts/calibrate_tracker OUT with live and drive options): camera:=false tracker_operator:=true. -->
  <arg name="scene_name" default="table1" doc="scene of config/scenes/ (table1, row6, ...)"/>
  <arg name="scene" default="$(find hrc_tool)/config/scenes/$(arg scene_name).yaml" doc="scene YAML (overrides scene_name)"/>
  <arg name="sim_config" default="$(find hrc_tool)/config/sim.yaml" doc="YAML with the station nodes' parameters"/>
  <arg name="real_time_factor" default="0" doc="sim seconds per wall second; &lt;= 0 = as fast as possible (the clock still waits for every camera frame)"/>
  <arg name="camera_info_url" default="" doc="sim_camera: publish this camera_info YAML (camera_calibration layout) instead of the exact K"/>
  <arg name="output" default="log" doc="node output: log or screen"/>
  <arg name="camera" default="true" doc="run sim_camera with the board (hand-eye); false for the tracker calibration alone"/>
  <arg name="tracker_operator" default="false" doc="run tracker_operator: the sim tracker's view of an operator holding the hand at the EE (scripts/calibrate_tracker --live)"/>
  <arg name="tracker_extrinsics" default="$(find hrc_tool)/config/extrinsics/sim_tracker.yaml" doc="tracker_operator: the simulated tracker's true pose"/>

  <param name="use_sim_time" value="true"/>
  <rosparam command="load" file="$(arg sim_config)"/>
  <node pkg="hrc_tool" type="robot_sim" name="robot_sim" output="$(arg output)" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="play_sound" value="false"/>
    <param name="camera_sync" value="$(arg camera)"/>  <!-- no camera: the clock never waits for frames -->
  </node>
  <node if="$(arg camera)" pkg="hrc_tool" type="sim_camera" name="sim_camera" output="$(arg output)" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="calibration_board" value="true"/>
    <param name="camera_info_url" value="$(arg camera_info_url)"/>
  </node>
  <node if="$(arg tracker_operator)" pkg="hrc_tool" type="tracker_operator" name="tracker_operator" output="$(arg output)" required="true">
    <param name="tracker_extrinsics" value="$(arg tracker_extrinsics)"/>
  </node>
</launch>
