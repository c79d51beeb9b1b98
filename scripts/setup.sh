#!/usr/bin/env bash
# Installs the Debian packages Retrace needs (only those missing), then configures and builds.
# Usage: scripts/setup.sh [--all] [--sanitize] [--build-dir DIR]
#   (default) what the main job needs: the library, the simulator and the `retrace` command
#   --all     also the tests, the benchmarks and the ROS 1 node (what scripts/test.sh runs)
# A build folder set up with --all keeps everything; without it, only `retrace` is rebuilt.
# Idempotent and non-interactive; uses sudo when not run as root.
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
all=false
bench=ON
cmake_extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --all) all=true ;;
    # -O1 -g1 (line tables): what ASan recommends, and it compiles 2-3x faster than -O2 -g.
    --sanitize) all=true; build_dir=build-asan; cmake_extra+=(-DRETRACE_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
                  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"); bench=OFF ;;
    --build-dir) build_dir="$2"; shift ;;
    -h|--help) sed -n 2,7p "$0"; exit 0 ;;
    *) echo "setup.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done

packages=(build-essential cmake pkg-config git
  libeigen3-dev libopencv-dev libyaml-cpp-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libmujoco-dev libqhull-dev libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev)
# The tests, benchmarks and the ROS node (--all).
all_packages=(libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev
  # ROS 1 (the robot node in ros/; the build skips it when these are absent)
  libroscpp-dev librosbag-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev
  libstd-srvs-dev libvisualization-msgs-dev libdiagnostic-msgs-dev libros-rosgraph-msgs-dev
  libmessage-filters-dev libtf2-ros-dev libtf2-geometry-msgs-dev
  ros-core python3-std-srvs
  # The ROS command-line clients the README uses (rostopic echo, rosrun, tf_echo) and the safety
  # tests' independent listener
  python3-geometry-msgs python3-sensor-msgs python3-nav-msgs python3-diagnostic-msgs
  python3-rosgraph-msgs rosbash tf-tools)

$all && packages+=("${all_packages[@]}")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all packages present"
fi

# ccache (when installed) makes a rebuild of unchanged sources, as in repeated CI runs, cheap.
command -v ccache >/dev/null && cmake_extra+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
jobs=$(nproc 2>/dev/null || echo 2)
targets=()
if $all; then
  cmake_extra+=(-DRETRACE_BUILD_TESTS=ON -DRETRACE_BUILD_ROS=ON -DRETRACE_BUILD_BENCH=$bench)
else
  # A new build folder gets only what the main job needs; one set up with --all keeps the rest.
  [ -f "$build_dir/CMakeCache.txt" ] ||
    cmake_extra+=(-DRETRACE_BUILD_TESTS=OFF -DRETRACE_BUILD_BENCH=OFF -DRETRACE_BUILD_ROS=OFF)
  targets=(--target retrace)
fi
cmake -S . -B "$build_dir" "${cmake_extra[@]}" >/dev/null
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"
echo "setup: built into $build_dir/"
