#!/usr/bin/env bash
# Real-data acceptance of import -> teach -> repeat: KITTI frames imported twice (even frames for
# teach, odd ones for repeat, odometry with the default drift model), then the odd frames must
# localise against the even frames' map. Usage: kitti_repeat.sh PATH_TO_RETRACE DATA_DIR
# Exits 77 (skipped) when the data is absent.
set -u
bin="$1"
data="$2/kitti-stereo-seq1"
[ -d "$data" ] || { echo "real data not found: $data"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$bin" -q import kitti "$data" --out "$work/even" --stride 2 --offset 0 || fail "import even"
"$bin" -q import kitti "$data" --out "$work/odd" --stride 2 --offset 1 || fail "import odd"
"$bin" -q teach "$work/even" --out "$work/map.rmap" || fail "teach"
"$bin" -q repeat "$work/odd" --map "$work/map.rmap" --out "$work/rep" || fail "repeat"
for f in frames.csv summary.json plot.png; do
  [ -s "$work/rep/$f" ] || fail "repeat did not write $f"
done
value() { grep "\"$1\":" "$work/rep/summary.json" | head -1 | sed 's/.*: *//; s/,$//'; }
rate=$(value localisation_rate)
err_m=$(value translation_m_median)
err_deg=$(value yaw_deg_median)
echo "KITTI repeat on odd frames: localisation rate $rate, median error $err_m m, $err_deg deg"
awk -v r="$rate" 'BEGIN { exit !(r >= 0.95) }' || fail "localisation rate $rate < 0.95"
awk -v e="$err_m" 'BEGIN { exit !(e <= 0.05) }' || fail "median error $err_m m > 0.05 m"
awk -v e="$err_deg" 'BEGIN { exit !(e <= 0.2) }' || fail "median error $err_deg deg > 0.2 deg"
echo "kitti repeat: all checks passed"
