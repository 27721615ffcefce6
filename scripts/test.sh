#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
cd "$ROOT"
ruff check .
python -m pytest "$@"
