<launch>
  <!-- Main job until the pybullet station lands: the tool plus kinematic stand-ins
       (scene statics, a scripted human that respects the constraints, an EE that integrates
       the twist). Ends by itself with a session summary. -->
  <arg name="scene" default="$(find hrc_tool)/config/scenes/table1.yaml" doc="scene YAML"/>
  <arg name="order" default="[0, 1, 2, 3]" doc="WP visit order of the scripted human (scene indices)"/>
  <arg name="seed" default="0" doc="seed of the scripted human's task times and reach durations"/>
  <arg name="task_time_scale" default="1.0" doc="scale of the scene's task times (1 = as in the scene)"/>
  <arg name="output" default="screen" doc="node output: log or screen"/>
  <include file="$(find hrc_tool)/launch/tool.launch">
    <arg name="output" value="log"/>
  </include>
  <node pkg="hrc_tool" type="scene_publisher" name="scene_publisher" output="$(arg output)">
    <param name="scene" value="$(arg scene)"/>
  </node>
  <node pkg="hrc_tool" type="kinematic_robot" name="kinematic_robot" output="$(arg output)"/>
  <node pkg="hrc_tool" type="scripted_human" name="scripted_human" output="$(arg output)">
    <param name="scene" value="$(arg scene)"/>
    <rosparam param="order" subst_value="true">$(arg order)</rosparam>
    <param name="seed" value="$(arg seed)"/>
    <param name="task_time_scale" value="$(arg task_time_scale)"/>
  </node>
  <node pkg="hrc_tool" type="session_monitor" name="session_monitor" output="screen" required="true">
    <param name="scene" value="$(arg scene)"/>
  </node>
</launch>
