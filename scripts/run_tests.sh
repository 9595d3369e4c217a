#!/usr/bin/env bash
# The test command (README, .ci/run): set up the venv, lint the tree (ruff.toml), then run the whole suite.
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup_venv.sh"
VENV="${ARCHIE_VENV:-$ROOT/.venv}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d /tmp/archie-roslog.XXXXXX)}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
cd "$ROOT"
"$VENV/bin/ruff" check .
exec "$VENV/bin/python" -m pytest tests "$@"
