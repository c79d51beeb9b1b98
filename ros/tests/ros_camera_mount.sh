#!/usr/bin/env bash
# A camera's TF that differs from the one the map was taught with: the camera was remounted, or
# the URDF is wrong. The repeat reads the robot's pose through the taught mount; were the camera
# moved, every match would be off by the difference and the robot would steer off its route by
# it. Which of the two is wrong cannot be told, so repeat/start is refused, naming both mounts,
# and cmd_vel stays zero. (Map.ACameraMountedElsewhere... checks that a mount within the
# tolerance is accepted.)
# Usage: ros_camera_mount.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master
teach_map 4 "$out/map.rmap"

start_listener "$out/listener.log"
start_robot "$out/sim_robot.log" hallway --seed 4 "${size[@]}" --skip-teach \
  --camera-tf-yaw-deg 6 --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
# The robot asks again and again (as it does while a node waits for its sensors): 5 s of asking.
wait_for_line "$out/node.log" "cannot repeat: .*the camera is mounted .* 6.0 deg from where" 60
sleep 5
grep -o "the camera is mounted[^)]*)" "$out/node.log" | head -1
moving=$(awk '$1 == "cmd" && ($3 != 0 || $4 != 0)' "$out/listener.log" | wc -l)
[ "$moving" -eq 0 ] || fail "$moving non-zero commands with the mount refused"
grep -q "repeating on" "$out/node.log" && fail "the repeat started with the camera's TF turned 6 degrees"
echo "PASS"
