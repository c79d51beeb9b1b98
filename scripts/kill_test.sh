#!/usr/bin/env bash
# Kill -9 at random moments of sim record, teach, repeat, import and bench (a fresh one with
# --force, and one resumed), each writing over a previous output. After every kill the previous
# output must be byte-identical, or, when the kill came after the commit, the new output
# complete (equal to one made without a kill, timings aside); nothing but temporaries may be
# beside it, and after the next complete run nothing at all.
# Usage: scripts/kill_test.sh [KILLS [RETRACE [COMMAND...]]]
#   KILLS per command (default 20), RETRACE the binary (default build/retrace), COMMANDs among
#   record teach repeat import bench bench-resume (default all). KILL_TEST_SEED=N repeats a
#   run's kill moments. ctest runs it with 3 kills each (cli.kill, label slow).
set -u
case "${1:-}" in
  -h|--help) sed -n 2,10p "$0"; exit 0 ;;
esac
kills=${1:-20}
[[ "$kills" =~ ^[1-9][0-9]*$ ]] ||
  { echo "kill_test.sh: KILLS must be a positive whole number, not '$kills' (try --help)" >&2; exit 2; }
bin=${2:-build/retrace}
shift $(($# < 2 ? $# : 2))
commands=("$@")
[ ${#commands[@]} -gt 0 ] || commands=(record teach repeat import bench bench-resume)
[ -x "$bin" ] || { echo "kill_test.sh: no executable $bin (build first)" >&2; exit 2; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
seed=${KILL_TEST_SEED:-$((RANDOM * 32768 + RANDOM))}
RANDOM=$seed
echo "kill_test: $kills kills per command, KILL_TEST_SEED=$seed"
fail() { echo "FAIL: $*"; exit 1; }

# signature PATH [EXCLUDED...]: a file's checksum, or a folder's listing and every file's
# checksum; EXCLUDED files (relative names, timings in them) are listed but not compared.
# Temporaries are left out (a resumed bench has them inside its folder until the next run).
signature() {
  local p="$1"
  shift
  if [ -d "$p" ]; then
    (
      cd "$p" || exit 1
      find . -printf '%y %p\n' | LC_ALL=C sort | grep -v -E '\.retrace-(tmp|old)-'
      find . -type f -print0 | LC_ALL=C sort -z | xargs -0 -r md5sum |
        grep -v -E '\.retrace-(tmp|old)-' | while read -r sum name; do
        for x in "$@"; do [ "$name" = "./$x" ] && sum=-; done
        echo "$sum $name"
      done
    )
  elif [ -f "$p" ]; then
    md5sum <"$p"
  else
    echo missing
  fi
}
temporaries() { find "$1" -name '*.retrace-tmp-*' -o -name '*.retrace-old-*'; }
seconds() { date +%s.%N; }

# kill_loop NAME DIR OUT PREV REF DURATION [EXCLUDED... ] [-- KEPT...] == CMD...
# DIR holds only OUT, PREV (the previous output) and REF (the new output of an unkilled run);
# CMD writes OUT and takes about DURATION seconds; KEPT are parts of OUT that must stay
# byte-identical whatever the outcome.
kill_loop() {
  local name=$1 dir=$2 out=$3 prev=$4 ref=$5 duration=$6
  shift 6
  local excluded=() kept=()
  while [ "$1" != "--" ] && [ "$1" != "==" ]; do excluded+=("$1"); shift; done
  if [ "$1" = "--" ]; then
    shift
    while [ "$1" != "==" ]; do kept+=("$1"); shift; done
  fi
  shift
  local sig_prev sig_ref listing intact=0 committed=0 left=0
  sig_prev=$(signature "$prev")
  sig_ref=$(signature "$ref" "${excluded[@]}")
  rm -rf "$out" && cp -a "$prev" "$out"
  listing=$(ls -A "$dir")
  for _ in $(seq 1 "$kills"); do
    [ "$(signature "$out")" = "$sig_prev" ] || { rm -rf "$out" && cp -a "$prev" "$out"; }
    local delay
    delay=$(awk -v r="$RANDOM" -v d="$duration" 'BEGIN { printf "%.3f", r / 32768 * d }')
    "$@" </dev/null >/dev/null 2>&1 &
    local pid=$!
    sleep "$delay"
    kill -9 "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    local rc=$?
    sleep 0.2  # a bench's runs die with it (PR_SET_PDEATHSIG): let them go
    local sig
    sig=$(signature "$out")
    if [ "$sig" = "$sig_prev" ]; then
      intact=$((intact + 1))
    elif [ "$(signature "$out" "${excluded[@]}")" = "$sig_ref" ]; then
      committed=$((committed + 1))
    else
      fail "$name killed at ${delay} s (exit $rc): $out is neither the previous output nor the" \
        "complete new one: $(diff <(echo "$sig_prev") <(echo "$sig") | head -20)"
    fi
    for k in "${kept[@]}"; do
      [ "$(signature "$out/$k")" = "$(signature "$prev/$k")" ] ||
        fail "$name killed at ${delay} s: $out/$k changed"
    done
    [ "$(ls -A "$dir" | grep -v -E '\.retrace-(tmp|old)-')" = "$listing" ] ||
      fail "$name killed at ${delay} s left files beside its output: $(ls -A "$dir")"
    [ -n "$(temporaries "$dir")" ] && left=$((left + 1))
  done
  # The next run completes and leaves nothing behind.
  rm -rf "$out" && cp -a "$prev" "$out"
  "$@" </dev/null >/dev/null 2>&1 || fail "$name: the run after the kills failed"
  [ -z "$(temporaries "$dir")" ] || fail "$name: left after the next run: $(temporaries "$dir")"
  [ "$(signature "$out" "${excluded[@]}")" = "$sig_ref" ] || fail "$name: the next run differs"
  printf '%-12s %3d kills: previous output intact %d, new output complete %d; %d left' \
    "$name" "$kills" "$intact" "$committed" "$left"
  printf ' temporaries, all removed by the next run\n'
  total_kills=$((total_kills + kills)) total_intact=$((total_intact + intact))
  total_committed=$((total_committed + committed))
}

# timed DIR/NAME CMD...: runs CMD (writing DIR/NAME) and sets `duration` to its wall time.
timed() {
  local t0
  t0=$(seconds)
  "$@" </dev/null >/dev/null 2>&1 || fail "$*"
  duration=$(awk -v a="$t0" -v b="$(seconds)" 'BEGIN { printf "%.3f", b - a }')
}

wants() { [[ " ${commands[*]} " == *" $1 "* ]]; }

# Inputs: a short and a longer drive at 160x120 (the longer one for teach, repeat, import).
mkdir -p in
printf 'extends: hallway\nteach:\n  route: [[0, 0], [0.8, 0]]\n' >in/short.yaml
printf 'extends: hallway\nteach:\n  route: [[0, 0], [2.0, 0]]\n' >in/long.yaml
size=(--width 160 --height 120)
"$bin" -q sim record in/short.yaml --out in/short "${size[@]}" >/dev/null || fail "record short"
"$bin" -q sim record in/long.yaml --out in/long "${size[@]}" >/dev/null || fail "record long"
"$bin" -q teach in/short --out in/short.rmap >/dev/null || fail "teach short"
"$bin" -q teach in/long --out in/long.rmap >/dev/null || fail "teach long"
# A KITTI odometry sequence of a run's stereo pairs.
make_kitti() {
  mkdir -p "$2/image_0" "$2/image_1"
  cp "$1"/left/*.png "$2/image_0/" && cp "$1"/right/*.png "$2/image_1/"
  local c="$1/calibration.json"
  value() { grep "\"$1\"" "$c" | head -1 | sed 's/.*: *//; s/,$//'; }
  awk -v fx="$(value fx)" -v cx="$(value cx)" -v cy="$(value cy)" -v b="$(value baseline)" \
    'BEGIN { printf "P0: %s 0 %s 0 0 %s %s 0 0 0 1 0\n", fx, cx, fx, cy
             printf "P1: %s 0 %s %s 0 %s %s 0 0 0 1 0\n", fx, cx, -fx * b, fx, cy }' >"$2/calib.txt"
  awk -F, 'NR > 1 { printf "1 0 0 %s 0 1 0 0 0 0 1 %s\n", -$7, $6 }' "$1/frames.csv" >"$2/poses.txt"
}
make_kitti in/short in/kitti-short
make_kitti in/long in/kitti-long
total_kills=0 total_intact=0 total_committed=0

if wants record; then
  d=$work/record && mkdir -p "$d"
  "$bin" -q sim record in/short.yaml --out "$d/prev" "${size[@]}" >/dev/null || fail "record"
  timed "$bin" -q sim record in/short.yaml --seed 2 --out "$d/ref" "${size[@]}"
  kill_loop record "$d" "$d/out" "$d/prev" "$d/ref" "$duration" summary.json == \
    "$bin" -q sim record in/short.yaml --seed 2 --out "$d/out" "${size[@]}" --force
fi
if wants teach; then
  d=$work/teach && mkdir -p "$d"
  cp in/short.rmap "$d/prev.rmap"
  timed "$bin" -q teach in/long --out "$d/ref.rmap"
  kill_loop teach "$d" "$d/map.rmap" "$d/prev.rmap" "$d/ref.rmap" "$duration" == \
    "$bin" -q teach in/long --out "$d/map.rmap"
fi
if wants repeat; then
  d=$work/repeat && mkdir -p "$d"
  "$bin" -q repeat in/short --map in/short.rmap --out "$d/prev" >/dev/null || fail "repeat"
  timed "$bin" -q repeat in/long --map in/long.rmap --out "$d/ref"
  kill_loop repeat "$d" "$d/out" "$d/prev" "$d/ref" "$duration" frames.csv summary.json == \
    "$bin" -q repeat in/long --map in/long.rmap --out "$d/out" --force
fi
if wants import; then
  d=$work/import && mkdir -p "$d"
  "$bin" -q import kitti in/kitti-short --out "$d/prev" >/dev/null || fail "import"
  timed "$bin" -q import kitti in/kitti-long --out "$d/ref" --odometry vo
  kill_loop import "$d" "$d/out" "$d/prev" "$d/ref" "$duration" summary.json == \
    "$bin" -q import kitti in/kitti-long --out "$d/out" --odometry vo --force
fi
bench_args=(-q bench --scenarios in/short.yaml --methods ours "${size[@]}")
# Files with timings (or whole-bench figures of them) in a bench folder.
bench_timed=(results.json results.md short/ours/seed1/report.json short/ours/seed1/log.txt
  short/ours/seed2/report.json short/ours/seed2/log.txt)
if wants bench; then
  # A fresh bench of other settings (--force) over a finished one.
  d=$work/bench && mkdir -p "$d"
  "$bin" "${bench_args[@]}" --seeds 1 --out "$d/prev" >/dev/null || fail "bench"
  timed "$bin" "${bench_args[@]}" --seeds 1 --first-seed 2 --out "$d/ref"
  kill_loop bench "$d" "$d/out" "$d/prev" "$d/ref" "$duration" "${bench_timed[@]}" == \
    "$bin" "${bench_args[@]}" --seeds 1 --first-seed 2 --out "$d/out" --force
fi
if wants bench-resume; then
  # A bench killed before its second run, resumed: the finished run stays byte-identical, the
  # other appears whole or not at all.
  d=$work/bench-resume && mkdir -p "$d"
  timed "$bin" "${bench_args[@]}" --seeds 2 --out "$d/ref"
  cp -a "$d/ref" "$d/prev" && rm -r "$d/prev/short/ours/seed2"
  kill_loop bench-resume "$d" "$d/out" "$d/prev" "$d/ref" "$(awk -v d="$duration" \
    'BEGIN { print d * 0.6 }')" "${bench_timed[@]}" -- bench.json short/ours/seed1 == \
    "$bin" "${bench_args[@]}" --seeds 2 --out "$d/out"
fi
echo "kill_test: $total_kills kills, previous output intact $total_intact, new output" \
  "complete $total_committed, none damaged; nothing left after the next runs"
