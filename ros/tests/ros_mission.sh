#!/usr/bin/env bash
# Route networks over ROS, as an integrator would build one. Two teaches through retrace_node:
# the first corridor of office-network as route `main` (place `lobby` at its start), then, with
# `_teach_into:=true`, the branch into the room (place `room` at its end), which must be linked
# to `main` by a junction. Then missions on that map (`_goal:=...`, the robot skipping its own
# teach): from the lobby to the room, across the junction; and from the room back to the
# lobby, which no taught way leads to: refused before the robot moves. The first teach finds an
# earlier map at map_path: it is kept as map_path.~1~.
# Usage: ros_mission.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
seed=3
map="$out/network.rmap"
world() {  # world NAME ROUTE: office-network with that teach route
  printf 'extends: office-network\nname: %s\nteach:\n  route: %s\n' "$1" "$2" >"$out/$1.yaml"
}
world main '[[0, 0], [8, 0]]'
world branch '[[3, 0], [5.5, 0], [5.5, 4.2]]'
world lobby-to-room '[[0, 0], [5.5, 0], [5.5, 4.2]]'
world room-to-lobby '[[5.5, 3.6], [5.5, 4.2]]'

start_master
# An earlier map at map_path: a new teach replaces it, and keeps it as map_path.~1~.
printf 'RTMAP\0\0\0an earlier teach' >"$map"
cp "$map" "$out/earlier.rmap"
start_robot "$out/main.log" "$out/main.yaml" --seed $seed "${size[@]}" --out "$out/main"
start_node "$out/main-node.log" _map_path:="$map" _route_name:=main _start_place:=lobby
wait $sim || fail "teach and repeat of main failed: $(tail -3 "$out/main.log")"
kill -INT $node
wait $node || true
cmp -s "$out/earlier.rmap" "$map.~1~" || fail "the earlier map was not kept as $map.~1~"
grep -q "the previous map is kept as $map.~1~" "$out/main-node.log" ||
  fail "the node did not say where the earlier map is"

start_robot "$out/branch.log" "$out/branch.yaml" --seed $seed "${size[@]}" --out "$out/branch"
start_node "$out/branch-node.log" _map_path:="$map" _teach_into:=true _route_name:=into-room \
  _end_place:=room _goal:=room
wait $sim || fail "teach into the map and the mission after it failed: $(tail -3 "$out/branch.log")"
grep -o "route into-room of 2, [0-9]* junctions" "$out/branch-node.log" | head -1
grep -q "route into-room of 2, [1-9][0-9]* junctions" "$out/branch-node.log" ||
  fail "the branch was not linked to main by a junction"
kill -INT $node
wait $node || true

start_robot "$out/mission.log" "$out/lobby-to-room.yaml" --seed $seed "${size[@]}" \
  --skip-teach --out "$out/mission"
start_node "$out/mission-node.log" _map_path:="$map" _goal:=room
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point" "$out/mission.log" || true
grep "localised at" "$out/mission-node.log" | sed 's/.*mission/mission/' || true
[ $status -eq 0 ] || fail "the mission over ROS did not succeed (status $status)"
grep -q "junction" "$out/mission-node.log" || fail "the node's path did not cross a junction"
kill -INT $node
wait $node || true

# In the room, facing into it at the branch's end: no taught way leads from here back to the
# lobby. Refused, unmoved.
start_robot "$out/refused.log" "$out/room-to-lobby.yaml" --seed $seed "${size[@]}" \
  --skip-teach --out "$out/refused"
start_node "$out/refused-node.log" _map_path:="$map" _goal:=lobby
wait $sim || true
grep -q "mission refused" "$out/refused-node.log" ||
  fail "no refusal in the node's log: $(tail -3 "$out/refused-node.log")"
moved=$(json "$out/refused/report.json" 'r["repeat_distance_m"]')
python3 -c "import sys; sys.exit(0 if $moved < 0.05 else 1)" || fail "the refused mission moved $moved m"
echo "PASS"
