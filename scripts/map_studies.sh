#!/usr/bin/env bash
# Two map studies in simulation, with a table each (docs/benchmarks.md quotes them):
#   expansion   the closed-loop repeat of a changed world twice per seed: on the fresh map, which
#               it expands with the frames it could not match, then on that expanded map.
#   clustering  one drive through the repeat world, repeated offline (`retrace repeat`, map
#               expansion off so both maps see the same frames) against the clustered and the raw
#               (--no-cluster) map of the same teach drive: localisations per metre, PnP inliers.
# Usage: scripts/map_studies.sh [expansion|clustering|all] [--scenario S] [--seeds N]
#        [--out DIR] [--retrace BIN] [--width W --height H]
# Defaults: all; expansion on office-refurbished, clustering on office-refurbished and corridor;
# 3 seeds; out/map-studies; build/retrace; 320x240. Finished runs in DIR are kept (resumable).
set -euo pipefail
cd "$(dirname "$0")/.."

study=all scenario="" seeds=3 out=out/map-studies retrace=build/retrace width=320 height=240
while [ $# -gt 0 ]; do
  case "$1" in
    expansion|clustering|all) study="$1" ;;
    --scenario) scenario="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --out) out="$2"; shift ;;
    --retrace) retrace="$2"; shift ;;
    --width) width="$2"; shift ;;
    --height) height="$2"; shift ;;
    -h|--help) sed -n 2,12p "$0"; exit 0 ;;
    *) echo "map_studies.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$retrace" ] || { echo "map_studies.sh: no executable $retrace (build first)" >&2; exit 2; }
command -v jq >/dev/null || { echo "map_studies.sh: needs jq (apt install jq)" >&2; exit 2; }
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
size=(--width "$width" --height "$height")
mkdir -p "$out"

# `retrace sim` into DIR unless DIR/report.json exists; extra arguments go to sim.
sim_once() {
  local dir="$1"; shift
  [ -f "$dir/report.json" ] || "$retrace" -q sim "$@" "${size[@]}" --out "$dir" > "$dir.log" 2>&1 || true
  [ -f "$dir/report.json" ] || { echo "map_studies.sh: no report in $dir (see $dir.log)" >&2; exit 1; }
}

# One table row of a closed-loop report.
sim_row() {
  jq -r --arg run "$2" --arg seed "$1" '"| \($seed) | \($run) | \(.localizations)/\(.frames) | " +
    "\(.localizations / .repeat_distance_m * 10 | round / 10) | \(.expanded_frames) | " +
    "\(.status) | \(.endpoint_error_m * 1000 | round / 1000) |"' "$3/report.json"
}

expansion() {
  local s=${scenario:-office-refurbished} dir="$out/expansion-${scenario:-office-refurbished}"
  mkdir -p "$dir"
  {
    echo "Map expansion, $s, ${width}x${height}: each seed repeated on the fresh map, then on the"
    echo "map that first repeat expanded (OUT/seedN/first/map-expanded.rmap)."
    echo
    echo "| seed | repeat | localised | localisations / m | expanded frames | status | end error (m) |"
    echo "| --- | --- | --- | --- | --- | --- | --- |"
  } > "$dir/results.md"
  for k in $(seq 1 "$seeds"); do
    mkdir -p "$dir/seed$k"
    echo "expansion $s seed $k: first repeat (fresh map)"
    sim_once "$dir/seed$k/first" "$s" --seed "$k" --save-expanded
    echo "expansion $s seed $k: second repeat (expanded map)"
    sim_once "$dir/seed$k/second" "$s" --seed "$k" --map "$dir/seed$k/first/map-expanded.rmap"
    sim_row "$k" "fresh map" "$dir/seed$k/first" >> "$dir/results.md"
    sim_row "$k" "expanded map" "$dir/seed$k/second" >> "$dir/results.md"
  done
  cat "$dir/results.md"
}

clustering_one() {
  local s="$1" dir="$out/clustering-$1"
  mkdir -p "$dir"
  echo "expand_map: false" > "$dir/repeat.yaml"
  [ -f "$dir/teach/frames.csv" ] ||
    "$retrace" -q sim record "$s" --seed 1 "${size[@]}" --out "$dir/teach" > "$dir/teach.log" 2>&1
  [ -f "$dir/clustered.rmap" ] ||
    "$retrace" -q teach "$dir/teach" --out "$dir/clustered.rmap" > "$dir/teach-clustered.log" 2>&1
  [ -f "$dir/raw.rmap" ] ||
    "$retrace" -q teach "$dir/teach" --no-cluster --out "$dir/raw.rmap" > "$dir/teach-raw.log" 2>&1
  {
    echo "Clustering, $s, ${width}x${height}: drives through the repeat world (seeds 2..), each"
    echo "repeated offline against both maps of the teach drive (seed 1), map expansion off."
    echo
    echo "| drive seed | map | keyframes | localised | localisations / m | inliers median | inliers p10 | step median (ms) |"
    echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
  } > "$dir/results.md"
  for k in $(seq 2 $((seeds + 1))); do
    [ -f "$dir/drive$k/frames.csv" ] ||
      "$retrace" -q sim record "$s" --world repeat --seed "$k" "${size[@]}" --out "$dir/drive$k" \
        > "$dir/drive$k.log" 2>&1
    for m in clustered raw; do
      [ -f "$dir/repeat$k-$m/summary.json" ] ||
        "$retrace" -q repeat "$dir/drive$k" --map "$dir/$m.rmap" --config "$dir/repeat.yaml" \
          --out "$dir/repeat$k-$m" > "$dir/repeat$k-$m.log" 2>&1 || true
      local kf
      kf=$("$retrace" map info "$dir/$m.rmap" | awk '/keyframes/ {print $2; exit}')
      jq -r --arg seed "$k" --arg m "$m" --arg kf "$kf" '"| \($seed) | \($m) | \($kf) | " +
        "\(.localised)/\(.frames) | \(.localisations_per_m * 10 | round / 10) | " +
        "\(.inliers_median) | \(.inliers_p10) | \(.step_ms_median * 10 | round / 10) |"' \
        "$dir/repeat$k-$m/summary.json" >> "$dir/results.md"
    done
    echo "clustering $s drive $k: done"
  done
  cat "$dir/results.md"
}

case "$study" in
  expansion) expansion ;;
  clustering) for s in ${scenario:-office-refurbished corridor}; do clustering_one "$s"; done ;;
  all)
    expansion
    for s in ${scenario:-office-refurbished corridor}; do clustering_one "$s"; done ;;
esac
