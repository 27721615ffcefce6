#!/usr/bin/env bash
# The README's main command: set up if needed, then run one collaborative session of the
# Table 1 task in the simulated station (pybullet JACO2, camera, perception, simulated participant,
# the tool) on a private roscore and print its summary. Extra args go to station.launch, e.g.
# real_time_factor:=0 seed:=3 randomise_seed:=3 scene_name:=row6 gui:=true
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
set +u
source "$ROOT/scripts/env.sh"
set -u
export ROS_MASTER_URI="${HRC_MASTER_URI:-http://127.0.0.1:11411}"
exec roslaunch -p "${ROS_MASTER_URI##*:}" hrc_tool station.launch "$@"
