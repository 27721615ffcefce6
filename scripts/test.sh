#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
#   ./scripts/test.sh            the full run (what CI runs): ruff, mypy, every unit and integration test
#   ./scripts/test.sh --fast     the developer's loop: ruff, mypy and the ROS-free unit tests (tests/unit), no roscore
# Other arguments go to pytest (e.g. -k, a test path, -x).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
fast=0
args=()
for a in "$@"; do
    case "$a" in
        --fast) fast=1 ;;
        *) args+=("$a") ;;
    esac
done
# ruff sees *.py by itself; the extensionless Python scripts and node relays are listed by their shebang.
mapfile -t py_scripts < <(grep -l '^#!/usr/bin/env python3' scripts/* catkin_ws/src/hrc_tool/nodes/* 2>/dev/null || true)
ruff check . "${py_scripts[@]}"
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
if [ "$fast" -eq 1 ]; then
    # Unit tests only: cores, no master; the suite's guards (tests/conftest.py) apply as in the full run.
    exec python -m pytest -n "${HRC_TEST_WORKERS:-2}" --dist loadgroup --hypothesis-profile=ci tests/unit "${args[@]}"
fi
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
# Two pytest-xdist workers by default (the machine has 2 cores); HRC_TEST_WORKERS=0 runs one process (~23 min).
# The live tests go first, longest first (tests/conftest.py), each to whichever worker is free, except the whole
# station sessions (xdist_group "station_sessions"), which one worker runs in turn, and the `solo` tests (real-time
# graphs), which run with no other live test beside them. docs/developer.md ("Tests") describes the scheduling.
# A whole-run limit (HRC_TEST_TIME_LIMIT, a `timeout` duration; the run takes ~14 min on two workers, ~23 on one)
# under CI's 90 min: a run that hangs is stopped with every pytest process's stacks printed (tests/conftest.py)
# and fails with a message, instead of using up CI's time silently. Each test also has its own limits.
# At a terminal, `timeout --foreground` leaves the run in the terminal's process group so that Ctrl-C reaches it
# (on the limit, only pytest's main process is stopped then); elsewhere the whole process group is stopped.
workers="${HRC_TEST_WORKERS:-2}"
limit="${HRC_TEST_TIME_LIMIT:-50m}"
foreground=()
if [ -t 0 ]; then foreground=(--foreground); fi
status=0
timeout "${foreground[@]}" --kill-after=60s "$limit" \
    python -m pytest -n "$workers" --dist loadgroup --hypothesis-profile=ci --durations=25 "${args[@]}" || status=$?
if [ "$status" -eq 124 ]; then
    echo "[test] the run passed its $limit limit (HRC_TEST_TIME_LIMIT) and was stopped: the stacks above show where" >&2
fi
exit "$status"
