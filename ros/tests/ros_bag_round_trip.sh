#!/usr/bin/env bash
# A simulated drive recorded as a run directory and as a ROS 1 bag; the bag imported back into a
# run directory teaches the same map (keyframe counts, raw and clustered) as the original. The
# drive is recorded with --depth: the bag carries the depth images beside the right ones, and an
# import that reads no right images takes the depth.
# Usage: ros_bag_round_trip.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=$1
out=$2
rm -rf "$out"
mkdir -p "$out"
export EGL_PLATFORM=surfaceless
"$build/retrace" -q sim record hallway --seed 4 --width 320 --height 240 --depth --out "$out/run" \
  --bag "$out/run.bag" | grep -E "wrote|recorded"
depth_import=$("$build/retrace" -q bag import "$out/run.bag" --right /no/right/images --out "$out/depth-imported")
echo "$depth_import"
echo "$depth_import" | grep -q "depth" || { echo "FAIL: the --depth bag has no depth images"; exit 1; }
[ "$(ls "$out/depth-imported/depth" | wc -l)" -gt 10 ] || { echo "FAIL: no depth images imported"; exit 1; }
# An output inside a file is refused before the bag is read, naming the output.
echo x >"$out/plain"
status=0
msg=$("$build/retrace" -q bag import "$out/run.bag" --out "$out/plain/imported" 2>&1) || status=$?
[ $status -eq 1 ] && echo "$msg" | grep -q "output run directory" ||
  { echo "FAIL: bag import into a file: exit $status: $msg"; exit 1; }
"$build/retrace" -q bag import "$out/run.bag" --out "$out/imported"
"$build/retrace" -q teach "$out/run" --out "$out/run.rmap" | grep "^map" | tee "$out/run.txt"
"$build/retrace" -q teach "$out/imported" --out "$out/imported.rmap" | grep "^map" | tee "$out/imported.txt"
counts() { sed -E 's/.*: ([0-9]+ keyframes \([0-9]+ raw\), [0-9]+ points).*/\1/' "$1"; }
a=$(counts "$out/run.txt")
b=$(counts "$out/imported.txt")
[ "$(wc -l <"$out/run/frames.csv")" = "$(wc -l <"$out/imported/frames.csv")" ] || { echo "FAIL: frame counts differ"; exit 1; }
[ "$a" = "$b" ] || { echo "FAIL: run dir gives '$a', imported bag '$b'"; exit 1; }
echo "PASS: $a from both"
