<launch>
  <!-- The tool alone: the four nodes of the seed paper's Section 3. Use it with real hardware,
       a bag replay, or under station/demo launch files that provide the inputs. -->
  <arg name="config" default="$(find hrc_tool)/config/tool.yaml" doc="YAML with the nodes' parameters"/>
  <arg name="output" default="log" doc="node output: log or screen"/>
  <rosparam command="load" file="$(arg config)"/>
  <node pkg="hrc_tool" type="human_goal_prediction" name="human_goal_prediction" output="$(arg output)" respawn="true"/>
  <node pkg="hrc_tool" type="robot_goal" name="robot_goal" output="$(arg output)" respawn="true"/>
  <node pkg="hrc_tool" type="robot_stop" name="robot_stop" output="$(arg output)" respawn="true"/>
  <node pkg="hrc_tool" type="robot_twist" name="robot_twist" output="$(arg output)" respawn="true"/>
</launch>
