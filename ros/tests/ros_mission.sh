#!/usr/bin/env bash
# A mission over ROS: the office-network taught in process (three routes, junctions, places),
# then retrace_node given that map and `_goal:=room`, the robot at the lobby: the node localises
# on the whole network standing still, plans across the junction and drives there. The robot
# (skipping its own teach) scores the end against the route lobby -> room. Then a goal that
# cannot be reached from where the robot stands is refused at once, and the robot never moves.
# Usage: ros_mission.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
seed=3
"$build/retrace" -q sim office-network --seed $seed "${size[@]}" --out "$out/taught" \
  >"$out/taught.log" 2>&1 || fail "the in-process mission failed: $(tail -3 "$out/taught.log")"
# What the robot scores against: the lobby's start, the way to the room.
cat >"$out/lobby-to-room.yaml" <<'YAML'
extends: office-network
name: lobby-to-room
teach:
  route: [[0, 0], [5.5, 0], [5.5, 4.2]]
YAML

start_master
start_robot "$out/sim_robot.log" "$out/lobby-to-room.yaml" --seed $seed "${size[@]}" \
  --skip-teach --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/taught/map.rmap" _goal:=room
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|mission|localised at" "$out/sim_robot.log" "$out/node.log" || true
[ $status -eq 0 ] || fail "the mission over ROS did not succeed (status $status)"
grep -q "junction" "$out/node.log" || fail "the node's path did not cross a junction"
kill -INT $node
wait $node || true

# From the lobby no taught way leads to the start of the route out of the room (it starts
# inside the room, facing the door): refused before the robot moves.
start_robot "$out/sim_robot2.log" "$out/lobby-to-room.yaml" --seed $seed "${size[@]}" \
  --skip-teach --out "$out/ros-refused"
start_node "$out/node2.log" _map_path:="$out/taught/map.rmap" _goal:=room-door
wait $sim || true
grep -q "mission refused" "$out/node2.log" || fail "no refusal in the node's log"
moved=$(json "$out/ros-refused/report.json" 'r["repeat_distance_m"]')
python3 -c "import sys; sys.exit(0 if $moved < 0.05 else 1)" || fail "the refused mission moved $moved m"
echo "PASS"
