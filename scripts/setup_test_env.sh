#!/usr/bin/env bash
# Sets up the Python / ROS 2 Kilted test toolchain for slosh, from the package registries only:
#   .venv/          rclpy + Fast DDS + message packages as PyPI wheels, MCAP readers, pytest,
#                   and the colcon/ament/rosidl build set (no apt ROS, nothing to source system-wide)
#   build/ros/      colcon build tree of the interface package msg/ (slosh_msgs)
#   install/ros/    its install tree (merged layout)
#   .venv/slosh_env.sh   source this to get PATH, PYTHONPATH, LD_LIBRARY_PATH, AMENT_PREFIX_PATH
#
# Idempotent: each step is skipped when its stamp matches (pin list for the venv, content hash of
# msg/ for the build), so a second run takes a few seconds. `--force` redoes every step.
# Runs as root on Debian 12 with Python >= 3.10 at `python3` (override with PYTHON=...).
# It opens no DDS participant, so it needs no network namespace.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=$ROOT/.venv
BUILD=$ROOT/build/ros
INSTALL=$ROOT/install/ros
PYTHON=${PYTHON:-python3}
FORCE=0
[[ ${1:-} == --force ]] && FORCE=1

say() { printf '[setup_test_env] %s\n' "$*"; }
SECONDS=0

# Pinned working set (see shared notes ros2-toolchain.md). The ros-kilted-* wheels pin their own
# ros-* dependencies exactly, so pinning the top level fixes the whole ROS tree.
PKGS=(
  # runtime: rclpy alone has no middleware; Fast DDS is the only rmw shipped as a wheel
  ros-kilted-rclpy==9.1.2
  ros-kilted-rmw-fastrtps-cpp==9.3.3
  ros-kilted-builtin-interfaces==2.3.0
  ros-kilted-std-msgs==5.5.1
  ros-kilted-geometry-msgs==5.5.1
  ros-kilted-sensor-msgs==5.5.1
  ros-kilted-nav-msgs==5.5.1
  ros-kilted-diagnostic-msgs==5.5.1
  ros-kilted-rosgraph-msgs==2.3.0
  # MCAP / rosbag2 readers (two independent ones, to cross-check recordings)
  mcap==1.6.0
  mcap-ros2-support==0.6.0
  rosbags==0.11.9
  # test tools
  pytest==9.2.0
  numpy==2.4.6
  # the README's state-space example (python-control) and its test
  control==0.10.1
  scipy==1.17.1
  matplotlib==3.11.2
  # building msg/ into rclpy-usable type support
  ros-kilted-ament-cmake==2.7.3
  ros-kilted-ament-package==0.17.2
  ros-kilted-ament-cmake-include-directories==2.7.3
  ros-kilted-ament-cmake-ros-core==0.14.5
  ros-kilted-rosidl-default-generators==1.7.1
  ros-kilted-rosidl-core-generators==0.3.1
  catkin_pkg==1.1.1
  colcon-core==0.21.3
  colcon-cmake==0.2.30
  colcon-ros==0.5.0
  colcon-library-path==0.2.1
)

# ---- 1. system tools (apt only when something is missing) -------------------------------------
missing=()
command -v cmake   >/dev/null || missing+=(cmake)
command -v g++     >/dev/null || missing+=(g++)
command -v make    >/dev/null || missing+=(make)        # cmake's default generator
command -v ip      >/dev/null || missing+=(iproute2)    # scripts/netns.sh brings lo up with it
command -v unshare >/dev/null || missing+=(util-linux)  # scripts/netns.sh
command -v "$PYTHON" >/dev/null || missing+=(python3)
# Debian's own python3 ships venv without ensurepip unless python3-venv is installed.
if command -v "$PYTHON" >/dev/null && ! "$PYTHON" -c 'import ensurepip' 2>/dev/null; then
  missing+=(python3-venv)
fi
if ((${#missing[@]})); then
  say "apt-get install ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  mkdir -p "$ROOT/log"
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${missing[@]}"; } \
    > "$ROOT/log/apt.log" 2>&1 \
    || { say "apt-get failed, last lines of log/apt.log:"; tail -n 20 "$ROOT/log/apt.log"; exit 1; }
else
  say "system tools present (cmake, g++, make, ip, unshare)"
fi

# ---- 2. virtual environment ------------------------------------------------------------------
if [[ ! -x $VENV/bin/python ]]; then
  say "creating venv $VENV with $("$PYTHON" --version 2>&1)"
  "$PYTHON" -m venv "$VENV"
fi
# The venv's own interpreter decides the site-packages path (it may predate a newer python3).
pyver=$("$VENV/bin/python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
pip_hash=$( { printf '%s\n' "$pyver" "${PKGS[@]}"; } | sha256sum | cut -d' ' -f1)
pip_stamp=$VENV/.slosh_pip_stamp
if ((FORCE)) || [[ ! -f $pip_stamp || $(cat "$pip_stamp") != "$pip_hash" ]]; then
  say "pip install (${#PKGS[@]} pinned packages and their dependencies)"
  rm -f "$pip_stamp"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check "${PKGS[@]}"
  echo "$pip_hash" > "$pip_stamp"
else
  say "venv up to date"
fi

# ---- 3. patch the wheels' exported CMake include paths -------------------------------------------
# The *__rosidl_generator_pyExport.cmake files name the wheel build container's Python and numpy
# include dirs (/opt/python/cpXY-cpXY/...); CMake rejects non-existent INTERFACE_INCLUDE_DIRECTORIES,
# so point them at this venv's interpreter and numpy. Cheap, and a no-op once patched.
mapfile -t exports < <(grep -rlE '/opt/python/cp[0-9]+' "$VENV/share" --include='*Export.cmake' || true)
if ((${#exports[@]})); then
  py_inc=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
  np_inc=$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')
  say "patching ${#exports[@]} *Export.cmake include paths -> $py_inc, $np_inc"
  # numpy first: its path also starts with /opt/python/cpXY-cpXY/.
  sed -i -E \
    -e "s#/opt/python/cp[0-9]+-cp[0-9]+t?/lib/python3\.[0-9]+t?/site-packages/numpy/_core/include#${np_inc}#g" \
    -e "s#/opt/python/cp[0-9]+-cp[0-9]+t?/include/python3\.[0-9]+t?#${py_inc}#g" \
    "${exports[@]}"
  if grep -qlE '/opt/python/' "${exports[@]}"; then
    say "ERROR: unpatched /opt/python paths remain in:"; grep -lE '/opt/python/' "${exports[@]}"; exit 1
  fi
else
  say "*Export.cmake already patched"
fi

# ---- 4. build msg/ (slosh_msgs) with colcon ------------------------------------------------------
# Rebuild from scratch whenever any file under msg/ or the pin list changes (a clean build takes
# ~10 s and cannot leave stale generated types behind).
msg_hash=$( { echo "$pip_hash"; cd "$ROOT" && find msg -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum; } \
            | sha256sum | cut -d' ' -f1)
build_stamp=$INSTALL/.slosh_msgs_stamp
if ((FORCE)) || [[ ! -f $build_stamp || $(cat "$build_stamp") != "$msg_hash" ]]; then
  say "building slosh_msgs -> ${INSTALL#"$ROOT"/}"
  rm -rf "$BUILD" "$INSTALL"
  mkdir -p "$ROOT/log"
  (
    cd "$ROOT"
    # The venv is the only underlay: ament finds its packages through these two prefixes.
    export PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    unset PYTHONPATH
    "$VENV/bin/colcon" --log-base "$ROOT/log/ros" build \
      --base-paths msg --build-base "$BUILD" --install-base "$INSTALL" --merge-install \
      --event-handlers console_direct- \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      > "$ROOT/log/ros-build.log" 2>&1 \
      || { say "colcon build failed, last lines of log/ros-build.log:"; tail -n 40 "$ROOT/log/ros-build.log"; exit 1; }
  )
  echo "$msg_hash" > "$build_stamp"
else
  say "slosh_msgs up to date"
fi

# ---- 5. environment file -------------------------------------------------------------------------
# Written every run (cheap) so it always matches this checkout's paths.
site=lib/python$pyver/site-packages
cat > "$VENV/slosh_env.sh" <<EOF
# Generated by scripts/setup_test_env.sh; source it (bash/sh). Puts the venv's tools first and the
# slosh_msgs install tree on the Python, library and ament paths. Sourcing twice is harmless.
if [ "\${_SLOSH_ENV:-}" != "$VENV" ]; then
  export _SLOSH_ENV="$VENV"
  export VIRTUAL_ENV="$VENV"
  export PATH="$VENV/bin\${PATH:+:\$PATH}"
  export PYTHONPATH="$INSTALL/$site\${PYTHONPATH:+:\$PYTHONPATH}"
  export LD_LIBRARY_PATH="$INSTALL/lib:$VENV/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
  export AMENT_PREFIX_PATH="$INSTALL:$VENV\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$INSTALL:$VENV\${CMAKE_PREFIX_PATH:+:\$CMAKE_PREFIX_PATH}"
  export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
  export ROS_DISTRO=kilted
fi
EOF

# Import check only (no rclpy.init, so no DDS traffic and no namespace needed).
( . "$VENV/slosh_env.sh"; python -c 'from slosh_msgs.msg import InterfaceHeights, ProbeHeights' ) \
  || { say "ERROR: slosh_msgs does not import with .venv/slosh_env.sh"; exit 1; }
say "ready in ${SECONDS}s: source .venv/slosh_env.sh; run DDS processes via scripts/netns.sh"
