#!/usr/bin/env bash
# Create (or reuse) the project venv and install the pinned dependencies and the Archie
# Python packages (every ros2_ws/src/*/setup.py) into it. Idempotent: reinstalls only when a requirement file changed.
# Needs: python3 (3.11) with venv. Venv location: $ARCHIE_VENV or <repo>/.venv.
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="${ARCHIE_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
cd "$ROOT"
if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating venv $VENV" >&2
  if ! "$PYTHON" -m venv "$VENV"; then
    # Debian/Ubuntu ship venv separately (python3-venv); install it when we may, else say so.
    rm -rf "$VENV"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      echo "[setup] installing python3-venv with apt-get" >&2
      apt-get update -qq >&2 && apt-get install -y -qq python3-venv >&2
      "$PYTHON" -m venv "$VENV"
    else
      echo "[setup] error: '$PYTHON -m venv' failed; install the venv module (Debian/Ubuntu: sudo apt-get install python3-venv)" >&2
      exit 1
    fi
  fi
fi
stamp="$VENV/.archie-install-hash"
hash=$({ cat requirements.txt constraints.txt ros2_ws/src/*/setup.py ros2_ws/src/*/setup.cfg
         bash scripts/build_interfaces.sh --sources-hash; } | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$hash" ]; then
  echo "[setup] installing pinned dependencies (first run takes about a minute)" >&2
  "$VENV/bin/python" -m pip install -q --upgrade "pip>=24" >&2
  "$VENV/bin/python" -m pip install -q -r requirements.txt -c constraints.txt >&2
  "$VENV/bin/python" -m pip install -q --no-deps \
    $(for p in ros2_ws/src/*/setup.py; do printf -- '-e %s ' "$(dirname "$p")"; done) >&2
  # ROS interface packages (archie_msgs; tf2_msgs where no wheel has it): CMake build into the venv
  ARCHIE_VENV="$VENV" bash scripts/build_interfaces.sh
  echo "$hash" > "$stamp"
fi
