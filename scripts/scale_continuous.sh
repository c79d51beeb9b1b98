#!/usr/bin/env bash
# The scale study on one continuous route (docs/benchmarks.md, "One continuous 1 km route"):
# the teach drive (5 Hz camera, a keyframe on every frame), its map, a drive through the repeat
# world (2 Hz), then the per-frame cost of our localisation and of BVTR along it.
# Usage: scripts/scale_continuous.sh [--scenario FILE] [--out DIR] [--retrace BIN] [--bench BIN]
# Defaults: data/scenarios/route-1km.yaml, out/scale-continuous, build/retrace,
# build/bench/retrace_bench. Steps already done in DIR are kept (resumable).
set -euo pipefail
cd "$(dirname "$0")/.."

scenario=data/scenarios/route-1km.yaml out=out/scale-continuous retrace=build/retrace
bench=build/bench/retrace_bench
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$2"; shift ;;
    --out) out="$2"; shift ;;
    --retrace) retrace="$2"; shift ;;
    --bench) bench="$2"; shift ;;
    -h|--help) sed -n 2,7p "$0"; exit 0 ;;
    *) echo "scale_continuous.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done
for b in "$retrace" "$bench"; do
  [ -x "$b" ] || { echo "scale_continuous.sh: no executable $b (build first)" >&2; exit 2; }
done
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
mkdir -p "$out"
echo "camera_rate_hz: 5" > "$out/sim-teach.yaml"
echo "camera_rate_hz: 2" > "$out/sim-drive.yaml"
echo "keyframe_every: 1" > "$out/teach.yaml"
size=(--width 320 --height 240)
if [ ! -f "$out/teach/frames.csv" ]; then
  echo "recording the teach drive (this is the long step)"
  "$retrace" sim record "$scenario" --seed 1 "${size[@]}" --config "$out/sim-teach.yaml" \
    --out "$out/teach"
fi
[ -f "$out/map.rmap" ] ||
  "$retrace" teach "$out/teach" --config "$out/teach.yaml" --out "$out/map.rmap"
if [ ! -f "$out/drive/frames.csv" ]; then
  echo "recording the drive through the repeat world"
  "$retrace" sim record "$scenario" --world repeat --seed 2 "${size[@]}" \
    --config "$out/sim-drive.yaml" --out "$out/drive"
fi
"$retrace" map info "$out/map.rmap"
RETRACE_BENCH_TEACH_RUN="$out/teach" RETRACE_BENCH_MAP="$out/map.rmap" \
  RETRACE_BENCH_REPEAT_RUN="$out/drive" "$bench" --benchmark_filter=AlongRoute
