#!/usr/bin/env bash
# The README's main command: set up if needed, then run one collaborative session of the
# Table 1 task in the simulated station (pybullet JACO2, camera, perception, simulated participant,
# the tool) on a private roscore and print its summary. Extra args go to station.launch, e.g.
# real_time_factor:=0 seed:=3 randomise_seed:=3 scene_name:=row6 gui:=true
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
export ROS_MASTER_URI="${HRC_MASTER_URI:-http://127.0.0.1:11411}"
# The summary JSON tells whether the session completed (roslaunch's own exit status does not).
summary=""
for a in "$@"; do
  case "$a" in summary_file:=*) summary="${a#summary_file:=}" ;; esac
done
extra=()
if [ -z "$summary" ]; then
  summary="$(mktemp --suffix=.json)"
  extra=("summary_file:=$summary")
fi
status=0
roslaunch -p "${ROS_MASTER_URI##*:}" hrc_tool station.launch "$@" "${extra[@]}" || status=$?
# session_monitor ends the launch by exiting; roslaunch reports that as "REQUIRED process ... has died".
if [ "$status" -eq 0 ] && ! python3 -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1]))["complete"] else 1)' "$summary" 2>/dev/null; then
  echo "[run_demo] the session did not complete (see the summary above)" >&2
  status=1
fi
echo "[run_demo] session over (the 'REQUIRED process has died' banner above is how roslaunch ends the launch); summary: $summary"
exit "$status"
