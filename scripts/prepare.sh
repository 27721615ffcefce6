# Sourced by the README's commands: set up if needed (idempotent), then the project's shell
# environment. Defines ROOT (the repository).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
set +u  # ROS's setup.bash reads unset variables
source "$ROOT/scripts/env.sh"
set -u
