#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
# One process by default (~23 min); HRC_TEST_WORKERS=2 runs two pytest-xdist workers (13.1-15.0 min in seven clean-clone
# runs, 2026-12-17). Two workers stay opt-in: after the clock gate's controller stage and the deeper recording queues,
# three runs in a row passed, but the fourth had two live tests fail beside a station session (a study trial's human
# idle 23 points from lockstep with every event in place; the fault campaign's malformed burst), and a CI run that
# fails lands nothing. The live tests go first, longest first (tests/conftest.py), each to whichever worker is free,
# except the whole station sessions (xdist_group "station_sessions"), which one worker runs in turn, and the `solo`
# tests (real-time graphs), which run with no other live test beside them.
workers="${HRC_TEST_WORKERS:-0}"
python -m pytest -n "$workers" --dist loadgroup --hypothesis-profile=ci --durations=25 "$@"
