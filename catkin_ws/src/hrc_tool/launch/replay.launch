<launch>
  <!-- Replay a recorded session through the live tool: rosbag play (with the bag's clock) of only the
       tool's input topics into the tool's nodes, and rosbag record of what they output. The recorded
       outputs are not played, so they cannot collide with the live ones.
       Compare afterwards with scripts/replay_live (or read the output bag yourself).
       A bag with other topic names: list them in `topics` and map them with `remaps`, e.g.
         topics:="/kinect/hand /wp/poses ..." remaps:="/kinect/hand:=/human/hand_pose /wp/poses:=/workpieces/poses" -->
  <arg name="bag" doc="the recorded bag (absolute path)"/>
  <arg name="out" default="replayed.bag" doc="bag of the live tool's outputs (relative paths are under ROS_HOME, ~/.ros)"/>
  <arg name="profile" default="default" doc="tool parameters: default | paper (ignored when config is given)"/>
  <arg name="config" default="" doc="tool YAML to use instead of a profile (scripts/replay_live writes the bag's recorded parameters to one)"/>
  <arg name="single_process" default="false" doc="replay into the single-process tool node instead of the four nodes"/>
  <arg name="algorithm" default="1" doc="1 = the tool | 2 = the Algorithm 2 baseline node (a bag of a baseline session)"/>
  <arg name="baseline_config" default="$(find hrc_tool)/config/baseline.yaml" doc="algorithm:=2: the baseline's parameters (scripts/replay_live writes the bag's recorded ones)"/>
  <arg name="hand_time_source" default="" doc="receipt | stamp; empty = the profile's / config's"/>
  <arg name="topics" default="/workpieces/poses /workpieces/robot_goal_poses /workpieces/constraints /human/min_task_time /human/hand_pose /human/hand_pose_stamped /robot/ee_pose /robot/goal_done /human/task_done /safety/status"
       doc="the bag's topics to play (the tool's inputs)"/>
  <arg name="remaps" default="" doc="rosbag play remaps FROM:=TO, space-separated (a user's topic names to the tool's)"/>
  <arg name="start" default="0" doc="start this many s into the bag"/>
  <arg name="duration" default="0" doc="play only this many s of the bag (0 = all)"/>
  <arg name="rate" default="1.0" doc="playback rate (the tool runs on the bag's clock)"/>
  <arg name="delay" default="3.0" doc="s to wait after advertising before playing (the tool's nodes subscribe meanwhile)"/>
  <arg name="outputs" default="/human/goal_belief /robot/possible_goals /robot/stop /robot/twist /robot/twist_stamped /robot_twist/status /tool/ready /clock"
       doc="topics recorded into out"/>

  <arg name="_duration_opt" value="$(eval ('-u ' + str(arg('duration'))) if float(arg('duration')) > 0 else '')"/>

  <param name="use_sim_time" value="true"/>
  <include if="$(eval int(arg('algorithm')) == 1)" file="$(find hrc_tool)/launch/tool.launch">
    <arg name="profile" value="$(arg profile)"/>
    <arg if="$(eval config != '')" name="config" value="$(arg config)"/>
    <arg name="single_process" value="$(arg single_process)"/>
  </include>
  <!-- Algorithm 2: the baseline node as station.launch runs it (its status under baseline/status). -->
  <rosparam if="$(eval int(arg('algorithm')) == 2)" command="load" file="$(arg baseline_config)"/>
  <node if="$(eval int(arg('algorithm')) == 2)" pkg="hrc_tool" type="baseline" name="baseline" output="log">
    <remap from="robot_twist/status" to="baseline/status"/>
  </node>
  <param if="$(eval hand_time_source != '')" name="human_goal_prediction/hand_time_source" value="$(arg hand_time_source)"/>
  <node pkg="rosbag" type="record" name="replay_recorder" output="log"
        args="--lz4 --tcpnodelay -O $(arg out) $(arg outputs)"/>
  <node pkg="rosbag" type="play" name="replay_player" output="log" required="true"
        args="--clock -d $(arg delay) -r $(arg rate) -s $(arg start) $(arg _duration_opt) $(arg bag) --topics $(arg topics) $(arg remaps)"/>
</launch>
