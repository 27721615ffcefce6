<launch>
  <!-- Record a session with the real rosbag record (ROS 1 bag v2.0, lz4 chunks): every tool input and
       output, stop / goal / status topics, /clock, the skeleton, the human's task events, perception's
       status and, optionally, a small slow copy of the world camera. Included by station.launch
       (record:=true); also usable beside any graph with the same topic names. -->
  <arg name="bag" doc="output bag path (absolute, or relative to ROS_HOME); .bag is added if missing"/>
  <arg name="camera" default="none" doc="none | small (camera_throttle: one image per camera_period s, scaled by camera_scale)"/>
  <arg name="camera_period" default="2.0" doc="camera:=small: s of sim time between recorded images"/>
  <arg name="camera_scale" default="0.25" doc="camera:=small: image scale (0.25: 1280x720 -> 320x180)"/>
  <arg name="extra_topics" default="" doc="more topics to record, space-separated"/>
  <arg name="tool_inputs" default="/workpieces/poses /workpieces/robot_goal_poses /workpieces/constraints /human/min_task_time /human/hand_pose /human/hand_pose_stamped /robot/ee_pose /robot/ee_pose_stamped /robot/goal_done /human/task_done /safety/status"/>
  <!-- /robot/twist itself is not recorded: /robot/twist_stamped (its REP 147 twin, published with it) holds
       the same six numbers and the time they were computed; add it with extra_topics if you need it. -->
  <arg name="tool_outputs" default="/human/goal_belief /robot/possible_goals /robot/stop /robot/twist_stamped /robot_twist/status /tool/ready"/>
  <arg name="session" default="/clock /session/params /human/skeleton /human/task_events /perception/status /sim/workpieces/poses /rosout_agg"/>
  <arg name="camera_topics" value="$(eval '/camera/small/image_raw /camera/small/camera_info' if camera == 'small' else '')"/>

  <node pkg="hrc_tool" type="param_snapshot" name="param_snapshot" output="log"/>
  <node if="$(eval camera == 'small')" pkg="hrc_tool" type="camera_throttle" name="camera_throttle" output="log">
    <param name="period_s" value="$(arg camera_period)"/>
    <param name="scale" value="$(arg camera_scale)"/>
  </node>
  <node pkg="rosbag" type="record" name="recorder" output="log"
        args="--lz4 --tcpnodelay -O $(arg bag) $(arg tool_inputs) $(arg tool_outputs) $(arg session) $(arg camera_topics) $(arg extra_topics)"/>
</launch>
