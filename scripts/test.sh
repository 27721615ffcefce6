#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
# One process by default: on two workers (HRC_TEST_WORKERS=2, 12.8-15.2 min against ~22.5) four of eight clean-clone
# runs had a live timing test fail with a station session on the other worker, so CI stays serial until
# those tests wait for their work instead of the wall clock.
# The live tests go first, longest first (tests/conftest.py), each to whichever worker is free, except the
# whole station sessions (xdist_group "station_sessions"), which one worker runs in turn: two side by side
# overload the machine and the live arm drifts from lockstep beyond the tests' tolerances.
workers="${HRC_TEST_WORKERS:-0}"
python -m pytest -n "$workers" --dist loadgroup --hypothesis-profile=ci --durations=25 "$@"
