#!/usr/bin/env bash
# The hallway through ROS without lock step: the simulated robot runs in real time and never
# waits for the node (as a real robot), so synchronisation, odometry interpolation and the
# watchdog work on their own. It must still arrive without contact, as the in-process test does.
# From 8 s for 3 s the right camera's driver repeats its last image (the left is fine): the node
# says so and keeps none of those frames for the map, and the robot, which localises on the left
# image, drives on through it.
# Usage: ros_free_run.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master
start_robot "$out/sim_robot.log" hallway --seed 3 --width 320 --height 240 --free-run \
  --fault right-frozen@8+3 --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|localisations" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { echo "FAIL: sim robot exited with $status"; tail -30 "$out/node.log"; exit 1; }
r="$out/ros/report.json"
echo "cmd_vel $(json "$r" '"%.1f Hz (wall), node step %.1f ms median, %.1f ms p99" % (r["cmd_vel_rate_hz_wall"], r["step_ms_median"], r["step_ms_p99"])')"
[ "$(json "$r" 'r["arrived"] and r["collisions"] == 0 and r["endpoint_error_m"] < 0.15')" = True ] || { echo "FAIL"; exit 1; }
grep -q "right image: the same image .*: the frame is not kept for the map" "$out/node.log" ||
  { echo "FAIL: the frozen right image was not seen"; exit 1; }
echo "right image frozen 3 s: $(json "$r" '"driven %.2f m meanwhile" % r["faults"][0]["moved_during_m"]')"
[ "$(json "$r" 'r["faults"][0]["moved_during_m"] > 0.5')" = True ] ||
  { echo "FAIL: the robot stood for a frozen right image"; exit 1; }
echo "PASS"
