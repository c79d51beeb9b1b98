#!/usr/bin/env bash
# The scale study: a long route taught in pieces (generated worlds: office loops, warehouse
# aisles, curved corridors, each 20-80 m), joined into one chain by `retrace scale`, which
# reports the map's size on disk, load time and localisation time per frame along it.
# Usage: scripts/scale.sh [--metres M] [--out DIR] [--retrace BIN] [--width W --height H]
#        [--rate HZ]   (camera rate of the teach drives, default 10; lower records faster)
# Pieces already recorded and taught in DIR are kept (resumable); the study goes to DIR/study
# (scale.json, long.rmap, the plot), replaced on each run.
set -euo pipefail
cd "$(dirname "$0")/.."

metres=1000 out=out/scale retrace=build/retrace width=320 height=240 first_seed=1 rate=10
while [ $# -gt 0 ]; do
  case "$1" in
    --metres) metres="$2"; shift ;;
    --out) out="$2"; shift ;;
    --retrace) retrace="$2"; shift ;;
    --width) width="$2"; shift ;;
    --height) height="$2"; shift ;;
    --first-seed) first_seed="$2"; shift ;;
    --rate) rate="$2"; shift ;;
    -h|--help) sed -n 2,9p "$0"; exit 0 ;;
    *) echo "scale.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$retrace" ] || { echo "scale.sh: no executable $retrace (build first)" >&2; exit 2; }
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
mkdir -p "$out/pieces"
echo "camera_rate_hz: $rate" > "$out/sim.yaml"

route_m() {  # route length of a taught piece, from `retrace map info`
  "$retrace" map info "$1" | awk '/route length/ {print $3}'
}

total=0 seed=$first_seed
while awk -v t="$total" -v m="$metres" 'BEGIN {exit !(t < m)}'; do
  piece="$out/pieces/piece-$(printf %03d "$seed")"
  if [ ! -f "$piece/map.rmap" ]; then
    rm -rf "$piece" && mkdir -p "$piece"
    start=$(date +%s.%N)
    "$retrace" -q sim record "random:$seed" --seed "$seed" --width "$width" --height "$height" \
      --config "$out/sim.yaml" --out "$piece/run" > "$piece/record.log" 2>&1
    mid=$(date +%s.%N)
    "$retrace" -q teach "$piece/run" --out "$piece/map.tmp.rmap" > "$piece/teach.log" 2>&1
    end=$(date +%s.%N)
    mv "$piece/map.tmp.rmap" "$piece/map.rmap"
    awk -v a="$start" -v b="$mid" -v c="$end" 'BEGIN {printf "record_s %.1f\nteach_s %.1f\n", b - a, c - b}' \
      > "$piece/times.txt"
  fi
  len=$(route_m "$piece/map.rmap")
  total=$(awk -v t="$total" -v l="$len" 'BEGIN {print t + l}')
  echo "piece $seed: $len m (total $total m); $(tr '\n' ' ' < "$piece/times.txt")"
  seed=$((seed + 1))
done
awk '/teach_s/ {t += $2} /record_s/ {r += $2} END {printf "recording %.0f s, teaching (map build) %.0f s in all\n", r, t}' \
  "$out"/pieces/*/times.txt | tee "$out/build_times.txt"
# Not DIR itself: an output folder must not hold its input (the pieces).
"$retrace" scale "$out/pieces" --out "$out/study" --force
