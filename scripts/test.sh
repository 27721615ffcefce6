#!/usr/bin/env bash
# The README's test command: set up if needed (idempotent), lint, then run every test.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
set +u
source "$ROOT/scripts/env.sh"
set -u
cd "$ROOT"
ruff check .
python -m pytest "$@"
