#!/usr/bin/env bash
# One collaborative session of the Table 1 task in the pybullet station on a private roscore, then
# its summary. Extra args go to station.launch (e.g. real_time_factor:=0 randomise_seed:=3 gui:=true).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
set +u
source "$ROOT/scripts/env.sh"
set -u
export ROS_MASTER_URI="${HRC_MASTER_URI:-http://127.0.0.1:11411}"
exec roslaunch -p "${ROS_MASTER_URI##*:}" hrc_tool station.launch "$@"
