<?xml version="1.0"?>
<package format="2">
  <name>hrc_tool</name>
  <version>0.1.0</version>
  <description>
    Human-robot shared-workspace collaboration tool with task precedence constraints:
    human goal prediction (MaxEnt IOC), possible robot goals (Algorithm I), robot stop and
    robot twist (QMDP / hindsight optimisation), plus the simulated assembly station around it.
  </description>
  <maintainer email="hrc-tool@example.org">HRC tool developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>std_msgs</build_depend>
  <build_depend>geometry_msgs</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
</package>
