"""The cross-host tests' tracker host: the simulated participant started there once the robot host's master has
/use_sim_time (its nodes read it at init)."""

from __future__ import annotations

from pathlib import Path

from hrc_tool.experiment.harness import LiveSession
from hrc_tool.experiment.netns import Lab


def start_tracker_participant(lab: Lab, session: LiveSession, port: int, tmp_path: Path, scene: Path) -> dict[str, str]:
    """human.launch (participant seed 3, waiting for the tool) on the tracker host against the robot host's master;
    returns the tracker host's ROS environment for more nodes there."""
    tracker_env = lab.ros_env("tracker", "robot", port, session.env)
    tracker_env["ROS_HOME"] = str(tmp_path / "home_tracker")
    lab.wait_for_param("tracker", tracker_env, "/use_sim_time", "true")
    session.popen(lab.exec_cmd("tracker", ["roslaunch", "hrc_tool", "human.launch", "mode:=participant", "seed:=3",
                                           f"scene:={scene}", "wait_for_tool:=true", "output:=log"]),
                  tmp_path / "tracker_human.log", env=tracker_env)
    return tracker_env
