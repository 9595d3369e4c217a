#!/usr/bin/env bash
# The main command (README): set up the venv, then walk the paper's example in simulation
# with every node as its own process over DDS, record it to a bag and analyse it.
# Options go to archie_walk (see `bash scripts/run_walk.sh --help`).
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$ROOT/scripts/setup_venv.sh"
VENV="${ARCHIE_VENV:-$ROOT/.venv}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROOT/runs/ros_log}"
cd "$ROOT"
exec "$VENV/bin/archie_walk" "$@"
