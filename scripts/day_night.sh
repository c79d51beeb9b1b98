#!/usr/bin/env bash
# The day-and-night study (docs/benchmarks.md quotes it): teach each world at one hour, in
# daylight (`daylight: {hour: H}`, docs/scenarios.md) with the realistic camera, then repeat it at
# other hours of the day and night, in closed loop:
#   fresh        on the teach's map alone
#   expanded     on the teach's map expanded by one earlier repeat at the same hour (the paper's
#                expansion, one experience)
#   multi        on the multi-experience map: the teach's map after one learning repeat at every
#                hour of the study, each repeat starting from the map the one before saved
#                (--save-expanded: a repeat that did not arrive adds nothing), bounded per
#                keyframe and chosen from by experience triage
#   single-goal  the paper's single-goal ablation, fresh map
#   bvtr         the BVTR baseline (its own teach images)
# The learning repeats and the runs measured use different seeds. An hour whose world is an
# earlier hour's (the night's hours; 06:00 and 18:00) takes that hour's runs (world_key).
# Usage: scripts/day_night.sh [--worlds office,corridor] [--teach-hour 12]
#        [--hours 0,2,...,22] [--seeds 3] [--methods fresh,multi] [--jobs 2] [--out DIR]
#        [--retrace BIN] [--width W --height H]
# Defaults as shown; all methods: --methods fresh,expanded,multi,single-goal,bvtr. out/day-night,
# build/retrace, 320x240. Finished runs in DIR are kept (resumable). Writes DIR/results.md,
# DIR/results.csv and, when gnuplot is installed, DIR/WORLD.png (success and localised frames
# against the hour).
set -euo pipefail
cd "$(dirname "$0")/.."

worlds=office,corridor teach_hour=12 hours=0,2,4,6,8,10,12,14,16,18,20,22 seeds=3
methods=fresh,multi jobs=2 out=out/day-night retrace=build/retrace width=320 height=240
while [ $# -gt 0 ]; do
  case "$1" in
    --worlds) worlds="$2"; shift ;;
    --teach-hour) teach_hour="$2"; shift ;;
    --hours) hours="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --methods) methods="$2"; shift ;;
    --jobs) jobs="$2"; shift ;;
    --out) out="$2"; shift ;;
    --retrace) retrace="$2"; shift ;;
    --width) width="$2"; shift ;;
    --height) height="$2"; shift ;;
    -h|--help) sed -n 2,22p "$0"; exit 0 ;;
    *) echo "day_night.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
  shift
done
[ -x "$retrace" ] || { echo "day_night.sh: no executable $retrace (build first)" >&2; exit 2; }
command -v jq >/dev/null || { echo "day_night.sh: needs jq (apt install jq)" >&2; exit 2; }
for m in ${methods//,/ }; do
  case "$m" in fresh|expanded|multi|single-goal|bvtr) ;;
    *) echo "day_night.sh: unknown method '$m' (fresh, expanded, multi, single-goal, bvtr)" >&2
       exit 2 ;;
  esac
done
has() { [[ ",$methods," == *",$1,"* ]]; }
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
mkdir -p "$out"
out=$(cd "$out" && pwd)
# One study at a time in a folder: a second would rewrite the job lists the first is reading.
exec 9> "$out/.day_night.lock"
flock -n 9 || { echo "day_night.sh: another day_night.sh is running in $out (choose another --out)" >&2; exit 2; }
retrace=$(cd "$(dirname "$retrace")" && pwd)/$(basename "$retrace")
learn_seed=1000  # the learning repeats' seeds: never those of the runs measured (1..seeds)

# One run of `retrace sim` into DIR unless DIR/report.json exists; the arguments go to sim.
sim_once() {
  local dir="$1"; shift
  [ -f "$dir/report.json" ] && return 0
  "$retrace" -q sim "$@" --width "$width" --height "$height" --out "$dir" --force \
    > "$dir.log" 2>&1 || true
  [ -f "$dir/report.json" ] || echo "day_night.sh: no report in $dir (see $dir.log)" >&2
}
export -f sim_once
export retrace width height

# The world taught at teach_hour and repeated at hour H.
scenario_file() {
  local world="$1" hour="$2" f="$out/scenarios/$1-h$2.yaml"
  mkdir -p "$out/scenarios"
  [ -f "$f" ] || printf 'extends: %s\nname: %s-h%s\ncamera: {model: realistic}\ndaylight: {hour: %s}\nrepeat: {hour: %s}\n' \
    "$world" "$world" "$hour" "$teach_hour" "$hour" > "$f"
  echo "$f"
}

# Hours whose worlds are the same (the sun down, the same sky: every hour of the night, and
# 06:00 and 18:00, when the sun is on the horizon) give the same run for the same seed and map:
# the simulation is deterministic. The key of an hour's world, from the daylight model's
# defaults (src/sim/daylight.cpp): its hour while the sun is up, else the sky's brightness.
world_key() {
  awk -v h="$1" 'BEGIN { pi = atan2(0, -1); el = 60 * sin(pi * (h - 6) / 12);
    if (el > 1e-9) { printf "sun-%s", h; exit }
    sky = (el + 6) / 36; if (sky < 0) sky = 0; if (sky > 1) sky = 1; printf "dark-%.4f", sky }'
}
declare -A first_hour  # world key -> the first hour of the study with that world

# Queues the run DIR (an hour's, with the rest of the sim arguments) in $jobs_file, or, when an
# earlier hour had the same world, a copy of that hour's run (done by copy_same_worlds).
queue_run() {
  local hour="$1" dir="$2"; shift 2
  local key; key=$(world_key "$hour")
  local first=${first_hour[$key]:-$hour}
  first_hour[$key]=$first
  if [ "$first" = "$hour" ]; then
    echo "$dir $*" >> "$jobs_file"
  else
    echo "${dir/\/h$hour-//h$first-} $dir $first" >> "$copies_file"
  fi
}
# Starts the list of runs FILE (and its copies): queue_run adds to it.
new_job_list() {
  jobs_file="$1"
  : > "$jobs_file"
  : > "$copies_file"
  first_hour=()
}
copy_same_worlds() {
  while read -r from to hour; do
    [ -f "$to/report.json" ] && continue
    [ -f "$from/report.json" ] || continue
    mkdir -p "$to" && cp "$from/report.json" "$to/" &&
      echo "The world of this hour is that of $hour h: this is the run of $from." > "$to/SAME_WORLD"
  done < "$copies_file"
}

# The hours from the teach hour round the clock: the learning chain meets the dusk before the
# night, as a robot that works every day would.
chain_hours() {
  local later="" earlier=""
  for h in ${hours//,/ }; do
    if awk -v a="$h" -v b="$teach_hour" 'BEGIN { exit !(a >= b) }'; then later+="$h "; else earlier+="$h "; fi
  done
  echo "$later$earlier"
}

# The learning chain of a world: one repeat per hour (chain_hours), each on the map the one
# before saved. Prints the last map.
learn_chain() {
  local world="$1" map="$out/$world/teach/map.rmap" i=0
  for h in $(chain_hours); do
    local dir="$out/$world/learn/h$h"
    mkdir -p "$out/$world/learn"
    sim_once "$dir" "$(scenario_file "$world" "$h")" --seed $((learn_seed + i)) --map "$map" \
      --save-expanded --experience "learning repeat at $h h" --when "$h:00"
    [ -f "$dir/map-expanded.rmap" ] && map="$dir/map-expanded.rmap"
    i=$((i + 1))
  done
  echo "$map"
}

for world in ${worlds//,/ }; do
  mkdir -p "$out/$world"
  echo "== $world: teach at $teach_hour h" >&2
  sim_once "$out/$world/teach" "$(scenario_file "$world" "$teach_hour")" --seed $learn_seed
  [ -f "$out/$world/teach/map.rmap" ] || { echo "day_night.sh: $world: no teach map" >&2; exit 1; }
  # The runs that need no learned map, in parallel with the learning chain.
  copies_file="$out/$world/copies.txt"
  new_job_list "$out/$world/jobs-fresh.txt"
  for h in ${hours//,/ }; do
    f=$(scenario_file "$world" "$h")
    for k in $(seq 1 "$seeds"); do
      has fresh && queue_run "$h" "$out/$world/fresh/h$h-s$k" "$f" --seed "$k"
      has single-goal && queue_run "$h" "$out/$world/single-goal/h$h-s$k" "$f" --seed "$k" --method single-goal
      has bvtr && queue_run "$h" "$out/$world/bvtr/h$h-s$k" "$f" --seed "$k" --method bvtr
    done
    has expanded && echo "$out/$world/expanded/learn-h$h $f --seed $((learn_seed + 500)) --map $out/$world/teach/map.rmap --save-expanded --experience expansion --when $h:00" >> "$jobs_file"
  done
  mkdir -p "$out/$world"/{fresh,single-goal,bvtr,expanded,multi}
  chain_map="$out/$world/chain.txt"
  if has multi; then learn_chain "$world" > "$chain_map" & fi
  others=$jobs
  if has multi && [ "$jobs" -gt 1 ]; then others=$((jobs - 1)); fi
  echo "== $world: $(wc -l < "$jobs_file") runs without a learned map ($others at a time)" >&2
  xargs -P "$others" -L 1 bash -c 'sim_once "$@"' _ < "$jobs_file"
  wait
  copy_same_worlds
  # The runs on learned maps.
  new_job_list "$out/$world/jobs-learned.txt"
  for h in ${hours//,/ }; do
    f=$(scenario_file "$world" "$h")
    for k in $(seq 1 "$seeds"); do
      has multi && queue_run "$h" "$out/$world/multi/h$h-s$k" "$f" --seed "$k" --map "$(cat "$chain_map")"
    done
  done
  # Each hour's expanded map is its own: no copies.
  for h in ${hours//,/ }; do
    f=$(scenario_file "$world" "$h")
    for k in $(seq 1 "$seeds"); do
      has expanded && echo "$out/$world/expanded/h$h-s$k $f --seed $k --map $out/$world/expanded/learn-h$h/map-expanded.rmap" >> "$jobs_file"
    done
  done
  echo "== $world: $(wc -l < "$jobs_file") runs on learned maps" >&2
  xargs -P "$jobs" -L 1 bash -c 'sim_once "$@"' _ < "$jobs_file"
  copy_same_worlds
done

# Tables: one row per world, method and hour over the seeds.
csv="$out/results.csv"
echo "world,method,hour,runs,arrived,localised_fraction,localisations_per_m,end_error_median_m,end_error_worst_m,success" > "$csv"
for world in ${worlds//,/ }; do
  for m in ${methods//,/ }; do
    for h in ${hours//,/ }; do
      reports=$(ls "$out/$world/$m"/h$h-s*/report.json 2>/dev/null || true)
      [ -n "$reports" ] || continue
      # shellcheck disable=SC2086
      jq -s -r --arg w "$world" --arg m "$m" --arg h "$h" '
        (map(.endpoint_error_m) | sort) as $e |
        [$w, $m, $h, length, (map(select(.status == "arrived")) | length),
         ((map(.localizations) | add) / ([(map(.frames) | add), 1] | max) * 1000 | round / 1000),
         ((map(.localizations / ([.repeat_distance_m, 0.01] | max)) | add) / length * 10 | round / 10),
         ($e[(length - 1) / 2 | floor] * 1000 | round / 1000), ($e[-1] * 1000 | round / 1000),
         (map(select(.success)) | length)]
        | @csv' $reports >> "$csv"
    done
  done
done
{
  echo "Day and night, taught at $teach_hour h (realistic camera, ${width}x${height}, seeds 1-$seeds):"
  echo "success (arrived within the bench's tolerance) and arrived (the robot's own verdict) of"
  echo "runs, frames localised, localisations per metre, end error median / worst."
  echo
  echo "| world | method | hour | success | arrived | localised | per m | end error (m) |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
  tail -n +2 "$csv" | tr -d '"' | awk -F, '{printf "| %s | %s | %s | %s/%s | %s/%s | %.0f %% | %s | %s / %s |\n", $1, $2, $3, $10, $4, $5, $4, 100 * $6, $7, $8, $9}'
} > "$out/results.md"
cat "$out/results.md"

if command -v gnuplot >/dev/null; then
  for world in ${worlds//,/ }; do
    plot=""
    for m in ${methods//,/ }; do
      grep -q "^\"$world\",\"$m\"" "$csv" || continue
      grep "^\"$world\",\"$m\"" "$csv" | tr -d '"' > "$out/$world-$m.dat"
      plot+="'$out/$world-$m.dat' using 3:(\$10/\$4) with linespoints title '$m success', "
      plot+="'$out/$world-$m.dat' using 3:6 with linespoints dashtype 2 title '$m localised', "
    done
    [ -n "$plot" ] || continue
    gnuplot -e "set terminal pngcairo size 900,420; set output '$out/$world.png'; set datafile separator ',';
      set title '$world, taught at $teach_hour h: share of runs that succeeded (solid), of frames localised (dashed)';
      set xlabel 'hour'; set xrange [-1:23]; set xtics 0,2,22; set yrange [0:1.05]; set key outside right;
      plot ${plot%, }" && echo "wrote $out/$world.png"
  done
else
  echo "day_night.sh: gnuplot not installed (apt install gnuplot-nox): no plots" >&2
fi
