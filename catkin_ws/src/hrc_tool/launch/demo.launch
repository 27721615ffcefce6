<launch>
  <!-- The light variant of the station, without pybullet or a camera: the tool, the scene's WP
       statics (scene_publisher), a kinematic EE that integrates the twist (kinematic_robot), and a
       human: the simulated participant (skeleton_playback, human.launch) or the scripted human. The
       human node owns human/min_task_time. Ends by itself with a session summary (session_monitor). -->
  <arg name="scene" default="$(find hrc_tool)/config/scenes/table1.yaml" doc="scene YAML"/>
  <arg name="human" default="participant" doc="participant (skeleton_playback, simulated participant) or scripted (scripted_human: fixed order, no reaction to the robot)"/>
  <arg name="seed" default="0" doc="seed of the participant (or of the scripted human's task times)"/>
  <arg name="record_file" default="" doc="participant: save its skeleton session here (.npz/.csv); empty = no"/>
  <arg name="summary_file" default="" doc="write the session summary as JSON here; empty = no"/>
  <arg name="order" default="[0, 1, 2, 3]" doc="human:=scripted only: WP visit order (scene indices)"/>
  <arg name="task_time_scale" default="1.0" doc="human:=scripted only: scale of the scene's task times"/>
  <arg name="output" default="screen" doc="node output: log or screen"/>
  <include file="$(find hrc_tool)/launch/tool.launch">
    <arg name="output" value="log"/>
  </include>
  <node pkg="hrc_tool" type="scene_publisher" name="scene_publisher" output="$(arg output)">
    <param name="scene" value="$(arg scene)"/>
  </node>
  <node pkg="hrc_tool" type="kinematic_robot" name="kinematic_robot" output="$(arg output)"/>
  <include if="$(eval human == 'participant')" file="$(find hrc_tool)/launch/human.launch">
    <arg name="scene" value="$(arg scene)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="record_file" value="$(arg record_file)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
  <node if="$(eval human == 'scripted')" pkg="hrc_tool" type="scripted_human" name="scripted_human" output="$(arg output)">
    <param name="scene" value="$(arg scene)"/>
    <rosparam param="order" subst_value="true">$(arg order)</rosparam>
    <param name="seed" value="$(arg seed)"/>
    <param name="task_time_scale" value="$(arg task_time_scale)"/>
  </node>
  <node pkg="hrc_tool" type="session_monitor" name="session_monitor" output="screen" required="true">
    <param name="scene" value="$(arg scene)"/>
    <param name="summary_file" value="$(arg summary_file)"/>
  </node>
</launch>
