#!/usr/bin/env bash
# The README's main command: set up if needed, then run one collaborative session of the
# Table 1 task in the simulated station (pybullet JACO2, camera, perception, simulated participant,
# the tool) on a private roscore. Extra args go to station.launch, e.g.
# real_time_factor:=0 seed:=3 randomise_seed:=3 scene_name:=row6 gui:=true
#
# The terminal shows only what a user watches: one line per session event as it happens, a progress
# line, the summary, and any node's WARN/ERROR line or crash (something to act on). Everything else
# (roslaunch's own output, every node's log) goes to one directory under ROS_HOME/log, printed at the end.
# Exit status 1 when the session did not complete.
set -euo pipefail
here="$(dirname "${BASH_SOURCE[0]}")"

# Set-up output only matters when it fails: it is kept, and shown then.
setup_log="$(mktemp --suffix=.log)"
trap 'echo "[run_demo] set-up failed:" >&2; cat "$setup_log" >&2' EXIT
source "$here/prepare.sh" >"$setup_log" 2>&1
trap - EXIT
export ROS_MASTER_URI="${HRC_MASTER_URI:-http://127.0.0.1:11411}"

logs="${ROS_HOME:-$HOME/.ros}/log/demo-$(date +%Y%m%d-%H%M%S)-$$"
mkdir -p "$logs"
mv "$setup_log" "$logs/setup.log"
export ROS_LOG_DIR="$logs"   # every node's log file lands here too
console="$logs/console.txt"  # session_monitor's events, progress and summary (also kept as a log)
: >"$console"

# The summary JSON tells whether the session completed (roslaunch's own exit status does not).
summary=""
for a in "$@"; do
  case "$a" in summary_file:=*) summary="${a#summary_file:=}" ;; esac
done
extra=()
if [ -z "$summary" ]; then
  summary="$logs/summary.json"
  extra=("summary_file:=$summary")
fi
tty=false
[ -t 1 ] && tty=true

roslaunch -p "${ROS_MASTER_URI##*:}" hrc_tool station.launch "console:=$console" "console_tty:=$tty" "$@" "${extra[@]}" \
  >"$logs/roslaunch.log" 2>&1 &
launch=$!
# A background job of a script ignores Ctrl-C: pass it on, so that roslaunch shuts the nodes down.
interrupted=false
trap 'interrupted=true; kill -INT "$launch" 2>/dev/null || true' INT TERM

# The terminal: session_monitor's console on stdout; on stderr, the WARN/ERROR/FATAL lines of any node and
# roslaunch's reports of a node that died, except session_monitor's own clean end (it ends the launch by
# exiting; roslaunch calls that "REQUIRED process has died", with "process has finished cleanly").
strip_escapes() { sed -u -e 's/\x1b\[[0-9;]*m//g' -e 's/\x1b\][^\x07]*\x07//g' "$@"; }   # roslaunch's colours, titles
tail -n +1 -f --pid="$launch" "$console" &
shown=$!
erase=""
[ -t 2 ] && erase=$'\r\e[K'   # a fault line first erases the progress line it would otherwise run into
tail -n +1 -f --pid="$launch" "$logs/roslaunch.log" \
  | grep --line-buffered -E '\[(WARN|ERROR|FATAL)\]|process has died|has died!' \
  | grep --line-buffered -v -E 'REQUIRED process \[session_monitor-[0-9]+\] has died' \
  | strip_escapes -e "s/^/$erase/" >&2 &
faults=$!

status=0
while :; do
  wait "$launch" && break || status=$?
  kill -0 "$launch" 2>/dev/null || break   # ended (status kept), not just interrupted by a trapped signal
  status=0
done
wait "$shown" "$faults" 2>/dev/null || true

if [ "$interrupted" = true ] && [ ! -s "$summary" ]; then
  echo "[run_demo] interrupted before the session ended" >&2
  status=1
elif [ ! -s "$summary" ]; then   # no summary at all: the launch failed (a bad arg, a node's config error)
  echo "[run_demo] the session did not run; the end of roslaunch's output:" >&2
  tail -n 15 "$logs/roslaunch.log" | strip_escapes >&2
  status=1
elif ! python3 -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1]))["complete"] else 1)' "$summary"; then
  echo "[run_demo] the session did not complete (see the summary above)" >&2
  status=1
fi
echo "[run_demo] full logs: $logs (roslaunch.log, one log per node under its run id); summary: $summary"
exit "$status"
