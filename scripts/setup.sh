#!/usr/bin/env bash
# Sets up qmacn_ros for the pip-only path (no system ROS 2 needed):
#   1. creates .venv if it is missing,
#   2. installs the pinned dependencies of requirements.txt (skipped when unchanged),
#   3. builds qmacn_msgs (msg_defs/), qmacn_ros (repository root) and, where no installed ROS has it,
#      tf2_msgs (third_party/tf2_msgs, upstream's) with colcon into install/
#      (skipped when none of the build inputs changed; Python sources are symlinked, so editing
#      them needs no rebuild).
# Idempotent: a second run with nothing changed takes about a second.
# Usage: scripts/setup.sh [--force]     (--force reinstalls and rebuilds)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv"
PYTHON_BIN="${QMACN_PYTHON:-python3}"
FORCE=0
[[ "${1:-}" == "--force" ]] && FORCE=1

step() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }
fail() { printf '\033[31m[setup] FAILED:\033[0m %s\n' "$*" >&2; exit 1; }

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -d' ' -f1; }

# --- 1. virtual environment -------------------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]]; then
    command -v "$PYTHON_BIN" >/dev/null || fail "$PYTHON_BIN not found (need Python 3.11)"
    step "creating $VENV with $($PYTHON_BIN --version 2>&1)"
    "$PYTHON_BIN" -m venv "$VENV" || fail "could not create the virtual environment in $VENV"
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"

# --- 2. pinned dependencies ------------------------------------------------------------
REQ_STAMP="$VENV/.qmacn-requirements.sha256"
req_hash="$(hash_of requirements.txt)"
if [[ $FORCE == 1 || ! -f "$REQ_STAMP" || "$(cat "$REQ_STAMP")" != "$req_hash" ]]; then
    step "installing pinned dependencies from requirements.txt (first time: about 3 minutes)"
    start=$SECONDS
    if ! python -m pip install --disable-pip-version-check -q -r requirements.txt 2> >(grep -v "is ignored: it is neither a file nor a directory" >&2); then
        fail "pip could not install requirements.txt (see the pip error above)"
    fi
    echo "$req_hash" > "$REQ_STAMP"
    step "dependencies installed in $((SECONDS - start)) s"
else
    step "dependencies up to date"
fi

# --- 2b. relocate the wheels' CMake exports ----------------------------------------------
# The ROS wheels were built in a manylinux image: their exported CMake targets name that image's
# Python and numpy include folders (/opt/python/cp311-cp311/...), which do not exist here, and
# CMake refuses imported targets with missing include paths. Point them at this venv's folders.
py_include="$(python -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
np_include="$(python -c 'import numpy; print(numpy.get_include())')"
mapfile -t stale < <(grep -rl --include='*Export.cmake' '/opt/python/cp311-cp311/' "$VENV/share" 2>/dev/null || true)
if (( ${#stale[@]} )); then
    step "relocating ${#stale[@]} CMake export files of the ROS wheels to this venv"
    sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#${py_include}#g" \
           -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${np_include}#g" \
           "${stale[@]}"
fi

# --- 3. colcon build ---------------------------------------------------------------------
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
BUILD_STAMP="$ROOT/install/.qmacn-build.sha256"
build_inputs=(msg_defs/CMakeLists.txt msg_defs/package.xml msg_defs/msg/*.msg
              setup.py setup.cfg package.xml resource/qmacn_ros requirements.txt)
# tf2_msgs has no PyPI wheel: build the upstream package (third_party/tf2_msgs) unless an installed ROS
# (a system ROS 2, a wheel) already provides one; this workspace's own install does not count
base_paths=(. msg_defs) packages="qmacn_msgs and qmacn_ros"
tf2_found="$(python -c 'import os, tf2_msgs.msg; print(os.path.dirname(os.path.abspath(tf2_msgs.__file__)))' 2>/dev/null || true)"
if [[ -z "$tf2_found" || "$tf2_found" == "$ROOT/install/"* ]]; then
    base_paths+=(third_party/tf2_msgs) packages="tf2_msgs, $packages"
    build_inputs+=(third_party/tf2_msgs/CMakeLists.txt third_party/tf2_msgs/package.xml
                   third_party/tf2_msgs/*/*.msg third_party/tf2_msgs/*/*.srv third_party/tf2_msgs/*/*.action)
else
    step "using the installed tf2_msgs ($tf2_found)"
fi
build_hash="$( (hash_of "${build_inputs[@]}"; echo "${base_paths[*]}"; ls config/*.yaml config/*.rviz; ls policies/*.pt 2>/dev/null || true) | sha256sum | cut -d' ' -f1)"
if [[ $FORCE == 1 || ! -f "$BUILD_STAMP" || "$(cat "$BUILD_STAMP")" != "$build_hash" ]]; then
    step "building $packages with colcon (about 30 s, a minute with tf2_msgs)"
    mkdir -p log
    start=$SECONDS
    if ! colcon --log-base log build --base-paths "${base_paths[@]}" --symlink-install \
            --event-handlers console_direct- \
            --cmake-args -DCMAKE_PREFIX_PATH="$VENV" -DPython3_EXECUTABLE="$VENV/bin/python" \
                         -DBUILD_TESTING=OFF > log/colcon-build.txt 2>&1; then
        tail -n 40 log/colcon-build.txt >&2
        fail "colcon build failed (full log: $ROOT/log/colcon-build.txt)"
    fi
    echo "$build_hash" > "$BUILD_STAMP"
    step "built in $((SECONDS - start)) s"
else
    step "build up to date"
fi
step "ready: source scripts/env.sh"
