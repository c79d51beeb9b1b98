#!/usr/bin/env bash
# The hallway through ROS without lock step: the simulated robot runs in real time and never
# waits for the node (as a real robot), so synchronisation, odometry interpolation and the
# watchdog work on their own. It must still arrive without contact, as the in-process test does.
# Usage: ros_free_run.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master
start_robot "$out/sim_robot.log" hallway --seed 3 --width 320 --height 240 --free-run --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|localisations" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { echo "FAIL: sim robot exited with $status"; tail -30 "$out/node.log"; exit 1; }
r="$out/ros/report.json"
echo "cmd_vel $(json "$r" '"%.1f Hz (wall), node step %.1f ms median, %.1f ms p99" % (r["cmd_vel_rate_hz_wall"], r["step_ms_median"], r["step_ms_p99"])')"
[ "$(json "$r" 'r["arrived"] and r["collisions"] == 0 and r["endpoint_error_m"] < 0.15')" = True ] || { echo "FAIL"; exit 1; }
echo "PASS"
