#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
# Two pytest-xdist workers when the machine has two cores or more (HRC_TEST_WORKERS=N overrides; 0 = one process).
# CI ran one process (~23 min) while four of eight clean-clone runs on two workers had a live timing test fail beside
# another live test: the bag's live replay and the live tracker calibration are `solo` since, and a station session's
# controller, starved and left behind by the clock, is now waited for by robot_sim's clock gate (docs/station.md).
# The live tests go first, longest first (tests/conftest.py), each to whichever worker is free, except the
# whole station sessions (xdist_group "station_sessions"), which one worker runs in turn, and the `solo` tests
# (real-time graphs), which run with no other live test beside them.
cores="$(nproc 2>/dev/null || echo 1)"
workers="${HRC_TEST_WORKERS:-$([ "$cores" -ge 2 ] && echo 2 || echo 0)}"
python -m pytest -n "$workers" --dist loadgroup --hypothesis-profile=ci --durations=25 "$@"
