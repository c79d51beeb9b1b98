#!/usr/bin/env bash
# Teaches and repeats the hallway through ROS only (private rosmaster, retrace_sim_robot,
# retrace_node) and compares with the in-process `retrace sim` run of the same seed: both arrive,
# no contact, end-point errors within 1 cm of each other.
# Usage: ros_closed_loop.sh BUILD_DIR OUT_DIR [SCENARIO (hallway)]
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
scenario=${3:-hallway}
seed=3

"$build/retrace" -q sim "$scenario" --seed $seed "${size[@]}" --out "$out/in-process" >"$out/in-process.log" 2>&1 || true

start_master
start_robot "$out/sim_robot.log" "$scenario" --seed $seed "${size[@]}" --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|localisations|scans stopped" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { echo "FAIL: sim robot exited with $status"; tail -30 "$out/node.log"; exit 1; }

a=$(json "$out/in-process/report.json" 'r["endpoint_error_m"]')
b=$(json "$out/ros/report.json" 'r["endpoint_error_m"]')
echo "end-point error: in-process $a m, over ROS $b m"
echo "node step: $(json "$out/ros/report.json" '"%.1f ms median, %.1f ms p99" % (r["step_ms_median"], r["step_ms_p99"])')"
[ "$(json "$out/ros/report.json" 'r["arrived"] and r["collisions"] == 0')" = True ] || { echo "FAIL: did not arrive without contact"; exit 1; }
[ "$(json "$out/in-process/report.json" 'r["arrived"]')" = True ] || { echo "FAIL: the in-process run did not arrive"; exit 1; }
python3 -c "import sys; sys.exit(0 if abs($a - $b) <= 0.01 else 1)" || { echo "FAIL: end errors differ by more than 0.01 m"; exit 1; }
echo "PASS"
