#!/usr/bin/env bash
# Build the ROS 2 interface packages (ament_cmake + rosidl) with plain CMake and install them
# into the pip venv prefix, so `from archie_msgs.msg import GaitReference` works in
# <venv>/bin/python without sourcing any setup file.
#
# Packages built, in this order:
#   scripts/vendor/tf2_msgs   only when `import tf2_msgs.msg` fails in the venv (no wheel has
#                             it) or when this script installed it there before
#   ros2_ws/src/<pkg>         every package whose package.xml says <build_type>ament_cmake
#
# The venv is laid out like a ROS install prefix by the ros-jazzy-* wheels: libraries in
# <venv>/lib (put on LD_LIBRARY_PATH at interpreter start by ros_wheels_bootstrapper.pth),
# CMake configs and the ament index in <venv>/share, Python modules in
# <venv>/lib/python3.X/site-packages. CMAKE_INSTALL_PREFIX=<venv> installs into exactly that.
#
# Idempotent and fast: a package is skipped when its installed stamp
# (<venv>/share/<pkg>/.archie-source-hash) equals the hash of its sources (plus this script and
# the CMake workaround). --force rebuilds everything.
# Needs: the venv with requirements.txt installed, cmake >= 3.19, a C and C++ compiler, the
# Python headers. Missing cmake/g++ are installed with apt-get when running as root.
# Venv location: $ARCHIE_VENV or <repo>/.venv.
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ "${1:-}" = "--sources-hash" ]; then
  # One hash of every interface package source this script may build, itself and the CMake
  # workaround (for the reinstall stamp of scripts/setup_venv.sh); needs no venv.
  cd "$ROOT"
  { find scripts/vendor scripts/cmake -type f ! -name '*.pyc'
    for xml in ros2_ws/src/*/package.xml; do
      grep -q '<build_type>ament_cmake</build_type>' "$xml" && find "$(dirname "$xml")" -type f ! -name '*.pyc'
    done
    echo scripts/build_interfaces.sh
  } | LC_ALL=C sort | tr '\n' '\0' | xargs -0 sha256sum | sha256sum | cut -d' ' -f1
  exit 0
fi
VENV="${ARCHIE_VENV:-$ROOT/.venv}"
PY="$VENV/bin/python"
FORCE=0
[ "${1:-}" = "--force" ] && FORCE=1
PROJECT_INCLUDE="$ROOT/scripts/cmake/drop_missing_includes.cmake"
BUILD_ROOT="${ARCHIE_INTERFACES_BUILD_DIR:-$VENV/.archie-interfaces-build}"
log() { echo "[interfaces] $*" >&2; }

[ -x "$PY" ] || { log "error: no venv python at $PY (run scripts/setup_venv.sh)"; exit 1; }
VENV=$(cd "$VENV" && pwd) && PY="$VENV/bin/python"
# A parent process of another venv may have set the bootstrap guard: let this venv's python set
# its own LD_LIBRARY_PATH.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"

pkg_name() { sed -n 's:.*<name>\(.*\)</name>.*:\1:p' "$1/package.xml" | head -1; }
src_hash() {  # hash of every file of the package (path + content), this script and the workaround
  local dir=$1
  { (cd "$dir" && find . -type f ! -name '*.pyc' -print0 | LC_ALL=C sort -z | xargs -0 sha256sum)
    sha256sum "${BASH_SOURCE[0]}" "$PROJECT_INCLUDE" | cut -d' ' -f1
    "$PY" -c 'import sys; print(sys.version)'
  } | sha256sum | cut -d' ' -f1
}

# --- which packages -------------------------------------------------------------------------
pkgs=()
vendor_tf2="$ROOT/scripts/vendor/tf2_msgs"
if [ -f "$VENV/share/tf2_msgs/.archie-source-hash" ]; then
  pkgs+=("$vendor_tf2")   # ours: keep it up to date
elif ! "$PY" -c "import tf2_msgs.msg" >/dev/null 2>&1; then
  pkgs+=("$vendor_tf2")   # no wheel provides it
fi
for xml in "$ROOT"/ros2_ws/src/*/package.xml; do
  grep -q '<build_type>ament_cmake</build_type>' "$xml" && pkgs+=("$(dirname "$xml")")
done

todo=()
for dir in "${pkgs[@]}"; do
  name=$(pkg_name "$dir")
  stamp="$VENV/share/$name/.archie-source-hash"
  if [ "$FORCE" = 1 ] || [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$(src_hash "$dir")" ]; then
    todo+=("$dir")
  fi
done
if [ ${#todo[@]} = 0 ]; then
  log "interface packages up to date"
  exit 0
fi

# --- tools ----------------------------------------------------------------------------------
missing=()
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
{ command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1; } || missing+=(g++)
if [ ${#missing[@]} != 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    log "installing ${missing[*]} with apt-get"
    apt-get update -qq >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq cmake g++ >&2
  else
    log "error: missing ${missing[*]}; install them (Debian/Ubuntu: sudo apt-get install cmake g++)"
    exit 1
  fi
fi
cmake_version=$(cmake --version | sed -n 's/^cmake version \([0-9][0-9.]*\).*/\1/p')
if [ "$(printf '%s\n' 3.19 "$cmake_version" | sort -V | head -1)" != 3.19 ]; then
  log "error: cmake >= 3.19 needed (cmake_language DEFER), found ${cmake_version:-none}"; exit 1
fi
if ! "$PY" -c 'import os, sysconfig, sys; sys.exit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))'; then
  log "error: Python headers missing for $PY (Debian/Ubuntu system python: sudo apt-get install python3-dev)"
  exit 1
fi
for mod in ament_package catkin_pkg rosidl_generator_py rosidl_adapter; do
  "$PY" -c "import $mod" >/dev/null 2>&1 || { log "error: python module $mod missing in the venv (pip install -r requirements.txt -c constraints.txt)"; exit 1; }
done
[ -f "$VENV/share/rosidl_default_generators/cmake/rosidl_default_generatorsConfig.cmake" ] || {
  log "error: rosidl_default_generators not in $VENV/share (pip install -r requirements.txt -c constraints.txt)"; exit 1; }

# --- build ----------------------------------------------------------------------------------
jobs=$(nproc 2>/dev/null || echo 2)
for dir in "${todo[@]}"; do
  name=$(pkg_name "$dir")
  hash=$(src_hash "$dir")
  build="$BUILD_ROOT/$name"
  t0=$(date +%s)
  log "building $name ($dir)"
  rm -rf "$build" && mkdir -p "$build"
  if ! { cmake -S "$dir" -B "$build" \
           -DCMAKE_INSTALL_PREFIX="$VENV" -DCMAKE_PREFIX_PATH="$VENV" \
           -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
           -DPython3_EXECUTABLE="$PY" -DPYTHON_EXECUTABLE="$PY" \
           -DCMAKE_PROJECT_INCLUDE="$PROJECT_INCLUDE" \
         && cmake --build "$build" -j "$jobs"; } >"$build/build.log" 2>&1; then
    tail -40 "$build/build.log" >&2
    log "error: building $name failed; full log: $build/build.log"
    exit 1
  fi
  # Remove what an earlier build of this package installed (a message may have been removed).
  manifest="$VENV/share/$name/.archie-install-manifest"
  if [ -f "$manifest" ]; then
    while IFS= read -r f; do [ -n "$f" ] && rm -f "$f"; done < "$manifest"
  fi
  cmake --install "$build" >>"$build/build.log" 2>&1 || { tail -20 "$build/build.log" >&2; exit 1; }
  cp "$build/install_manifest.txt" "$manifest"
  echo "$hash" > "$VENV/share/$name/.archie-source-hash"
  log "installed $name into $VENV in $(( $(date +%s) - t0 )) s"
done
# Check from a fresh interpreter that every built package imports, typesupport included.
for dir in "${todo[@]}"; do
  name=$(pkg_name "$dir")
  "$PY" -c "
import importlib
m = importlib.import_module('$name.msg')
names = [n for n in dir(m) if n[:1].isupper()]
assert names, 'no messages in $name.msg'
for n in names:
    meta = type(getattr(m, n))
    meta.__import_type_support__()
    assert meta._TYPE_SUPPORT is not None, n
" || { log "error: $name installed but does not import in $PY"; exit 1; }
done
