#!/usr/bin/env bash
# Set up the mrfob workspace from nothing on a machine without ROS (pip path):
#   1. a virtual environment (.venv, or $MRFOB_VENV),
#   2. ROS 2 Jazzy wheels and every Python dependency at pinned versions (requirements/),
#   3. the fixes the wheels need to build an interface package (docs/pip_install.md),
#   4. colcon build of the four packages into install/, and their numba kernels compiled,
#   5. the `ros2` stand-in for ros2cli (devtools/ros2_pip), only where no `ros2` exists.
# Every step records a stamp of its inputs; a second run with nothing changed skips it.
# On a machine with ROS 2 Jazzy from apt, do not use this script: see docs/setup.md.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${MRFOB_VENV:-$ROOT/.venv}"
PYTHON="${MRFOB_PYTHON:-python3}"
PACKAGES=(mrfob_interfaces mrfob_sim mrfob_control mrfob_tools)
STEP='start'

log() { printf '[setup] %s\n' "$*"; }
fail() { printf '[setup] FAILED in step "%s": %s\n' "$STEP" "$*" >&2; exit 1; }
trap 'rc=$?; [ $rc -eq 0 ] || printf "[setup] FAILED in step \"%s\" (exit %s)\n" "$STEP" "$rc" >&2' EXIT

# stamp_ok NAME HASH: true when step NAME already ran with inputs HASH.
stamp_ok() { [ -f "$VENV/.mrfob-stamps/$1" ] && [ "$(cat "$VENV/.mrfob-stamps/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$VENV/.mrfob-stamps"; printf '%s' "$2" > "$VENV/.mrfob-stamps/$1"; }
hash_files() { cat "$@" | sha256sum | cut -d' ' -f1; }
# pip_quiet ARGS: run pip, keep its output in a log and show the log's tail only on failure.
pip_quiet() {
  local logfile="$VENV/.mrfob-pip.log"
  if "$VENV/bin/python" -m pip --disable-pip-version-check --no-input "$@" >"$logfile" 2>&1; then
    return 0
  fi
  grep -v 'is ignored: it is neither' "$logfile" | tail -n 25 >&2
  return 1
}

STEP='check machine'
[ "$(uname -m)" = 'x86_64' ] || fail "the ros-jazzy wheels exist for x86_64 only, not $(uname -m)"
command -v "$PYTHON" >/dev/null || fail "no $PYTHON on PATH"
pyver="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
case "$pyver" in 3.11|3.12) ;; *) fail "the ros-jazzy wheels need CPython 3.11 or 3.12, found $pyver" ;; esac
for tool in cmake gcc g++ make; do
  command -v "$tool" >/dev/null || fail "$tool is missing (Debian: apt-get install cmake build-essential)"
done
if [ -n "${ROS_DISTRO:-}" ] && [ -z "${MRFOB_FORCE_PIP:-}" ]; then
  fail "a ROS installation is sourced (ROS_DISTRO=$ROS_DISTRO); use colcon build directly (docs/setup.md)"
fi

STEP='virtual environment'
if [ ! -x "$VENV/bin/python" ]; then
  log "creating $VENV"
  "$PYTHON" -m venv "$VENV" || fail "python -m venv failed (Debian: apt-get install python3-venv)"
fi
touch "$VENV/COLCON_IGNORE"
VPY="$VENV/bin/python"
export PATH="$VENV/bin:$PATH"

STEP='install pinned packages'
req_hash="$(hash_files "$ROOT"/requirements/*.txt; echo "$pyver")"
if stamp_ok pip "$req_hash"; then
  log 'pinned packages: up to date'
else
  log 'installing ROS 2 Jazzy wheels and Python dependencies (pinned; ~1 min)'
  pip_quiet install -r "$ROOT/requirements/ros-jazzy.txt" -r "$ROOT/requirements/python.txt" \
      -c "$ROOT/requirements/constraints.txt" || fail 'pip install of requirements/ failed'
  "$VPY" -c 'import rclpy, numpy, scipy, numba, control, rosbags, mcap, yaml, pytest' \
    || fail 'packages installed but do not import'
  command -v colcon >/dev/null || fail 'colcon was not installed'
  stamp_set pip "$req_hash"
fi

STEP='fix ROS wheels for building'
fix_hash="$(hash_files "$ROOT/scripts/fix_ros_wheels.py"; echo "$req_hash")"
if stamp_ok fix "$fix_hash"; then
  log 'wheel fixes: up to date'
else
  "$VPY" "$ROOT/scripts/fix_ros_wheels.py" "$VENV" || fail 'could not patch the wheels'
  stamp_set fix "$fix_hash"
fi

STEP='colcon build'
# What needs a rebuild: manifests, CMake, messages, setup files, config and the *names* of
# Python files (a --symlink-install picks up edits to existing modules without a rebuild).
build_hash="$(cd "$ROOT" && {
  find "${PACKAGES[@]}" -type f ! -name '*.py' ! -name '*.pyc' ! -path '*/__pycache__/*' \
       -print0 | sort -z | xargs -0 sha256sum
  find "${PACKAGES[@]}" -type f -name '*.py' | sort
  find "${PACKAGES[@]}" -type f -name 'setup.py' -print0 | sort -z | xargs -0 cat
  echo "$req_hash"
} | sha256sum | cut -d' ' -f1)"
if stamp_ok build "$build_hash" && [ -f "$ROOT/install/setup.bash" ]; then
  log 'colcon build: up to date'
else
  log 'colcon build (interfaces ~30 s on 2 cores)'
  export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
  (cd "$ROOT" && colcon --log-base log build --symlink-install \
      --base-paths "${PACKAGES[@]}" \
      --build-base build --install-base install \
      --event-handlers console_cohesion- summary+ status- \
      --cmake-args -DPython3_EXECUTABLE="$VPY" -DBUILD_TESTING=OFF -Wno-dev \
      2> >(grep -v "in the environment variable AMENT_PREFIX_PATH doesn't contain any" >&2)) \
    || fail 'colcon build failed (see log/latest_build)'
  # (The filtered warning says the virtual environment, an ament prefix of pip's wheels, has
  # no local_setup.* file: true and harmless, it is not a colcon install space.)
  stamp_set build "$build_hash"
fi

STEP='numba cache'
# numba's on-disk cache (cache=True) is invalidated by the file of the function it compiled,
# not by the files of the jitted functions it calls: after a change of such a callee (a new
# argument of pd_step, say) a caller whose own file did not change would run its stale
# machine code. So the cache goes whenever any package source changed.
src_hash="$(cd "$ROOT" && find "${PACKAGES[@]}" -type f -name '*.py' -print0 | sort -z \
            | xargs -0 cat | sha256sum | cut -d' ' -f1)"
if stamp_ok numba "$src_hash"; then
  log 'numba cache: up to date'
else
  (cd "$ROOT" && find "${PACKAGES[@]}" -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) \
     -delete)
  log 'numba cache: cleared (sources changed); compiling the kernels into it (~15 s)'
  # Once here rather than in every process that starts before the cache is written
  # (mrfob_tools/kernel_cache.py); a failure only costs that time later.
  mkdir -p "$ROOT/log"
  if "$ROOT/scripts/in_env" python -m mrfob_tools.kernel_cache >"$ROOT/log/kernel_cache.log" 2>&1; then
    log 'numba cache: kernels compiled (log/kernel_cache.log)'
  else
    log "numba cache: $(tail -n 1 "$ROOT/log/kernel_cache.log")"
  fi
  stamp_set numba "$src_hash"
fi

STEP='ros2 command'
# Never shadow a real ros2cli: install the stand-in only where no other `ros2` is on PATH.
other_ros2="$(PATH="${PATH#"$VENV/bin:"}" command -v ros2 || true)"
if [ -n "$other_ros2" ] && [ "$other_ros2" != "$VENV/bin/ros2" ]; then
  log "ros2: using the existing $other_ros2 (stand-in not installed)"
else
  # pip's in-tree build/ and egg-info copies are left out, or every install would change it.
  shim_hash="$(find "$ROOT/devtools/ros2_pip" \( -name build -o -name '*.egg-info' \) -prune \
               -o -type f \( -name '*.py' -o -name '*.toml' -o -path '*/bin/*' \) -print0 \
               | sort -z | xargs -0 cat | sha256sum | cut -d' ' -f1)"
  if stamp_ok ros2 "$shim_hash" && [ -x "$VENV/bin/ros2" ]; then
    log 'ros2 stand-in: up to date'
  else
    log 'installing the ros2 stand-in (run, param, topic, node, lifecycle, bag) into the virtual environment'
    # A fresh build: setuptools keeps the modules of earlier builds in build/lib, which the
    # wheel would install again after they were removed from the source.
    rm -rf "$ROOT/devtools/ros2_pip/build" "$ROOT/devtools/ros2_pip/ros2_pip.egg-info"
    pip_quiet install --no-deps --no-build-isolation "$ROOT/devtools/ros2_pip" \
      || fail 'pip install of devtools/ros2_pip failed'
    [ -x "$VENV/bin/ros2" ] || fail 'the ros2 stand-in did not install'
    stamp_set ros2 "$shim_hash"
  fi
fi

STEP='done'
log "ready: source scripts/env.sh, or run commands through scripts/in_env"
