<launch>
  <!-- The tool alone: the four nodes of the seed paper's Section 3 (the default graph), or the same
       logic in one process (single_process:=true: node "tool", the same topics, no hops between the
       steps). Use it with real hardware, a bag replay, or under station/demo launch files that
       provide the inputs. Both read the same YAML: blocks per node, probability_threshold at the top. -->
  <arg name="profile" default="default" doc="parameter profile: default (config/tool.yaml) | paper (config/tool_paper.yaml: the paper exactly, every key cites its source)"/>
  <arg name="config" default="$(eval find('hrc_tool') + '/config/' + ('tool.yaml' if arg('profile') == 'default' else 'tool_' + arg('profile') + '.yaml'))"
       doc="YAML with the nodes' parameters (overrides profile)"/>
  <arg name="single_process" default="false" doc="run ToolCore in one node (tool) instead of the four nodes"/>
  <arg name="output" default="log" doc="node output: log or screen"/>
  <arg name="respawn_delay" default="0.0" doc="s, roslaunch waits this long before respawning a node that died"/>
  <arg name="launch_prefix" default="" doc="prefix for every tool node's command, e.g. 'chrt -f 10' (real-time scheduling: needs CAP_SYS_NICE or root) or 'nice -n -5'; empty = as started"/>
  <rosparam command="load" file="$(arg config)"/>
  <group unless="$(arg single_process)">
    <node pkg="hrc_tool" type="human_goal_prediction" name="human_goal_prediction" output="$(arg output)" respawn="true" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)"/>
    <node pkg="hrc_tool" type="robot_goal" name="robot_goal" output="$(arg output)" respawn="true" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)"/>
    <node pkg="hrc_tool" type="robot_stop" name="robot_stop" output="$(arg output)" respawn="true" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)"/>
    <node pkg="hrc_tool" type="robot_twist" name="robot_twist" output="$(arg output)" respawn="true" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)"/>
  </group>
  <node if="$(arg single_process)" pkg="hrc_tool" type="tool" name="tool" output="$(arg output)" respawn="true" respawn_delay="$(arg respawn_delay)" launch-prefix="$(arg launch_prefix)"/>
</launch>
