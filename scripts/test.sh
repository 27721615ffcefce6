#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
mypy   # [tool.mypy] in pyproject.toml: every source tree, strict on hrc_common and the tool's cores
# Hypothesis with a fixed seed and no example database, so that CI and local runs see the same examples.
python -m pytest --hypothesis-profile=ci --durations=25 "$@"
