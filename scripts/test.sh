#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
# Two pytest-xdist workers by default (the machine has 2 cores); HRC_TEST_WORKERS=0 runs one process (~23 min).
# The live tests go first, longest first (tests/conftest.py), each to whichever worker is free, except the whole
# station sessions (xdist_group "station_sessions"), which one worker runs in turn, and the `solo` tests (real-time
# graphs), which run with no other live test beside them. README ("Tests") has the clean-clone runs behind this.
workers="${HRC_TEST_WORKERS:-2}"
python -m pytest -n "$workers" --dist loadgroup --hypothesis-profile=ci --durations=25 "$@"
