#!/usr/bin/env bash
# The README's main command: set up if needed, then run one collaborative session of the
# Table 1 task on a private roscore and print its summary. Extra args go to demo.launch.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
set +u
source "$ROOT/scripts/env.sh"
set -u
export ROS_MASTER_URI="${HRC_MASTER_URI:-http://127.0.0.1:11411}"
exec roslaunch -p "${ROS_MASTER_URI##*:}" hrc_tool demo.launch "$@"
