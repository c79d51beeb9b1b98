#!/usr/bin/env bash
# Makes docs/ros-rviz.png: retrace_node and RViz (launch file) with retrace_sim_robot repeating
# the hallway in real time, captured under Xvfb halfway through the repeat.
# Needs: apt install rviz xvfb x11-apps netpbm. Usage: ros/tools/rviz_screenshot.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
out=$(mktemp -d)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$port ROS_HOME="$out/home" ROS_PACKAGE_PATH="$PWD/$build"
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1 EGL_PLATFORM=surfaceless DISPLAY=:$((90 + RANDOM % 9))
pids=()
trap 'for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; sleep 2; rm -rf "$out"' EXIT
Xvfb "$DISPLAY" -screen 0 1200x800x24 +extension GLX >"$out/xvfb.log" 2>&1 &
pids+=($!)
roslaunch -p "$port" ros/launch/retrace.launch sim:=true rviz:=true map_path:="$out/map.rmap" \
  >"$out/launch.log" 2>&1 &
pids+=($!)
sleep 8
"$build/retrace_sim_robot" hallway --seed 3 --width 320 --height 240 --rate 1 --out "$out/run" \
  >"$out/sim.log" 2>&1 &
pids+=($!)
for _ in $(seq 180); do grep -q "repeating on" "$out/sim.log" && break; sleep 1; done
sleep 11
xwd -root -silent | xwdtopnm 2>/dev/null | pnmtopng >docs/ros-rviz.png
echo "wrote docs/ros-rviz.png"
