#!/usr/bin/env bash
# Mid-repeat safety: repeat/pause gives zero commands and the robot stands (repeat/start resumes);
# later the laser topic stops: within 0.5 s (simulated time; the scan timeout is 3 periods of the
# 10 Hz laser, never below 0.3 s) retrace_node commands zero velocity,
# keeps it, and its diagnostics say the scan went stale.
# Usage: ros_pause_and_scan_dropout.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"

start_master
start_robot "$out/sim_robot.log" hallway --seed 5 --width 320 --height 240 --pause-at 3 --pause-for 2 --drop-scan-at 8 --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|localisations|scans stopped|paused at" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { echo "FAIL: sim robot exited with $status"; tail -30 "$out/node.log"; exit 1; }
r="$out/ros/report.json"
echo "paused: largest command $(json "$r" 'r["pause"]["max_command"]'), moved $(json "$r" 'r["pause"]["moved_after_first_second_m"]') m"
[ "$(json "$r" 'r["pause"]["max_command"] == 0 and 0 <= r["pause"]["moved_after_first_second_m"] < 0.005')" = True ] || { echo "FAIL: the robot moved while paused"; exit 1; }
[ "$(json "$r" 'r["pause"]["moved_after_resume_m"] > 0.3')" = True ] || { echo "FAIL: the repeat did not resume"; exit 1; }
echo "zero velocity $(json "$r" 'r["scan_dropout"]["zero_velocity_after_s"]') s after the scans stopped: $(json "$r" 'r["scan_dropout"]["why"]')"
[ "$(json "$r" '0 <= r["scan_dropout"]["zero_velocity_after_s"] <= 0.5')" = True ] || { echo "FAIL: no zero velocity within 0.5 s"; exit 1; }
[ "$(json "$r" '"laser scan stale" in r["scan_dropout"]["why"]')" = True ] || { echo "FAIL: diagnostics do not say why"; exit 1; }
echo "PASS"
