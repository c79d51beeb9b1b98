#!/usr/bin/env bash
# A laser whose scans arrive 0.5 s after they were taken (stamped when taken), lock step: the
# hallway with a crate half-way. The node gives the repeater the odometry pose of each scan's
# instant, which places it where it was taken: the robot detours and arrives. Placed at the pose
# of now, the walls and the crate moved with the robot and the repeat ended blocked (measured).
# Usage: ros_late_laser.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
cat >"$out/hallway-crate.yaml" <<'YAML'
name: hallway-crate
extends: hallway
repeat:
  obstacles:
    - {name: crate, at_route: 0.5, size: [0.6, 0.6, 0.9], style: crate}
YAML
start_master
start_robot "$out/sim_robot.log" "$out/hallway-crate.yaml" --seed 3 "${size[@]}" \
  --scan-latency 0.5 --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { tail -20 "$out/node.log"; fail "the repeat with late scans failed (exit $status)"; }
[ "$(json "$out/ros/report.json" 'r["arrived"] and r["collisions"] == 0 and r["endpoint_error_m"] < 0.15')" = True ] ||
  fail "did not arrive without contact"
echo "PASS"
