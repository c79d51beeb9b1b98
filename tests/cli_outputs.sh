#!/usr/bin/env bash
# Output safety, crafted outputs as a user gives them (README "Outputs"): every command with
# --out refuses a device, a FIFO, its own input, an output inside an input or holding one, and a
# non-empty folder without --force, with exit 1 and a message naming the path, before any work;
# a command that fails part-way (a full disk) leaves the previous output byte-identical; nothing
# is ever left behind, and what a killed command left is removed by the next one.
# Usage: cli_outputs.sh PATH_TO_RETRACE
set -u
bin="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
fail() { echo "FAIL: $*"; exit 1; }

# Everything under $work: each path with its type, and each file's checksum.
state() {
  find . -printf '%y %p\n' | LC_ALL=C sort
  find . -type f -print0 | LC_ALL=C sort -z | xargs -0 -r md5sum
}
# refused CODE PATTERN... -- CMD...: exit CODE, each PATTERN (fixed text) in the output, and
# nothing under $work created, removed or changed.
refused() {
  local code="$1" patterns=()
  shift
  while [ "$1" != "--" ]; do patterns+=("$1"); shift; done
  shift
  local before after
  before=$(state)
  out=$(timeout 120 "$@" </dev/null 2>&1)
  local rc=$?
  [ "$rc" -eq "$code" ] || fail "exit $rc (want $code): $* -> $out"
  for p in "${patterns[@]}"; do
    echo "$out" | grep -qF -- "$p" || fail "no '$p' in: $* -> $out"
  done
  after=$(state)
  [ "$after" = "$before" ] ||
    fail "$* changed files: $(diff <(echo "$before") <(echo "$after") | head -20)"
}
no_leftovers() {
  local left
  left=$(find "$work" -name '*.retrace-tmp-*' -o -name '*.retrace-old-*')
  [ -z "$left" ] || fail "temporaries left behind: $left"
}
# "${full_disk[@]}" KB CMD...: CMD with files limited to KB kilobytes, writes beyond failing as
# on a full disk (EFBIG instead of ENOSPC).
full_disk=(bash -c 'trap "" XFSZ; ulimit -f "$0"; exec "$@"')
# make_kitti RUN DIR: a recorded run's stereo pairs as a KITTI odometry sequence.
make_kitti() {
  mkdir -p "$2/image_0" "$2/image_1"
  cp "$1"/left/*.png "$2/image_0/" && cp "$1"/right/*.png "$2/image_1/"
  local fx cx cy b
  value() { grep "\"$1\"" "$2" | head -1 | sed 's/.*: *//; s/,$//'; }
  fx=$(value fx "$1/calibration.json") cx=$(value cx "$1/calibration.json")
  cy=$(value cy "$1/calibration.json") b=$(value baseline "$1/calibration.json")
  awk -v fx="$fx" -v cx="$cx" -v cy="$cy" -v b="$b" 'BEGIN {
    printf "P0: %s 0 %s 0 0 %s %s 0 0 0 1 0\n", fx, cx, fx, cy
    printf "P1: %s 0 %s %s 0 %s %s 0 0 0 1 0\n", fx, cx, -fx * b, fx, cy }' > "$2/calib.txt"
  awk -F, 'NR > 1 { printf "1 0 0 %s 0 1 0 0 0 0 1 %s\n", -$7, $6 }' "$1/frames.csv" > "$2/poses.txt"
}

cat > tiny.yaml <<'YAML'
extends: hallway
teach:
  route: [[0, 0], [0.8, 0]]
YAML
size=(--width 160 --height 120)
# The previous outputs the refused commands must leave alone.
"$bin" -q sim record tiny.yaml --out run "${size[@]}" >/dev/null || fail "record"
"$bin" -q teach run --out map.rmap >/dev/null || fail "teach"
"$bin" -q repeat run --map map.rmap --out rep >/dev/null || fail "repeat"
make_kitti run kitti
"$bin" -q import kitti kitti --out imported >/dev/null || fail "import kitti"
echo "a vocabulary" > vocab.rvoc  # only named: the output check comes before it is read
mkdir -p nopieces
no_leftovers

# Devices and FIFOs are never replaced (a copy of /dev/null and of /dev/full when root, FIFOs
# otherwise), nor is a symbolic link to a device followed into it.
if [ "$(id -u)" -eq 0 ]; then
  mknod null c 1 3 && mknod full c 1 7 && kind="character device"
else
  mkfifo null full && kind="FIFO"
fi
mkfifo fifo
ln -s /dev/null devlink
for o in null full fifo devlink; do
  k=$kind
  [ "$o" = fifo ] && k=FIFO
  [ "$o" = devlink ] && k="symbolic link to /dev/null"
  refused 1 "$work/$o" "$k" -- "$bin" teach run --out "$work/$o"
  refused 1 "$work/$o" "$k" -- "$bin" sim record tiny.yaml --out "$work/$o" "${size[@]}" --force
  refused 1 "$work/$o" "$k" -- "$bin" repeat run --map map.rmap --out "$work/$o" --force
  refused 1 "$work/$o" "$k" -- "$bin" import kitti kitti --out "$work/$o" --force
  refused 1 "$work/$o" "$k" -- "$bin" map plot map.rmap --out "$work/$o"
  refused 1 "$work/$o" "$k" -- "$bin" vocab train run/left --out "$work/$o"
  refused 1 "$work/$o" "$k" -- "$bin" sim tiny.yaml --out "$work/$o" "${size[@]}" --force
  refused 1 "$work/$o" "$k" -- "$bin" scale nopieces --out "$work/$o" --force
  refused 1 "$work/$o" "$k" -- "$bin" bench --scenarios tiny.yaml --out "$work/$o"
done
if "$bin" sim record --help | grep -q -- --bag; then
  refused 1 "$work/null" "$kind" -- "$bin" sim record tiny.yaml --out new "${size[@]}" \
    --bag "$work/null"
  refused 1 "lies inside the output run directory" -- "$bin" sim record tiny.yaml --out new \
    "${size[@]}" --bag new/drive.bag
fi
[ -c /dev/null ] && [ -L devlink ] && [ -p fifo ] || fail "a device, FIFO or link was replaced"

# An output that is an input, lies inside one or holds one (replacing it would delete it).
refused 1 "output folder $work/run is the input run directory" -- \
  "$bin" repeat run --map map.rmap --out "$work/run"
refused 1 "is the input run directory" -- "$bin" repeat run --map map.rmap --out run/ --force
refused 1 "$work/run/rep lies inside the input run directory" -- \
  "$bin" repeat run --map map.rmap --out "$work/run/rep"
refused 1 "lies inside the output folder $work" "which would be replaced" -- \
  "$bin" repeat run --map map.rmap --out "$work" --force
refused 1 "$work/run/map.rmap lies inside the input run directory" -- \
  "$bin" teach run --out "$work/run/map.rmap"
refused 1 "$work/map.rmap is the input map" -- "$bin" map plot map.rmap --out "$work/map.rmap"
refused 1 "$work/vocab.rvoc is the input vocabulary" -- \
  "$bin" teach run --vocab vocab.rvoc --out "$work/vocab.rvoc"
refused 1 "$work/kitti/run lies inside the input folder" -- \
  "$bin" import kitti kitti --out "$work/kitti/run"
refused 1 "lies inside the input image or folder" -- "$bin" vocab train run/left --out run/left/v
mkdir -p scen && cp tiny.yaml scen/
refused 1 "input scenario file" "which would be replaced" -- \
  "$bin" sim record scen/tiny.yaml --out scen "${size[@]}" --force
refused 1 "$work/tiny.yaml is a regular file, not a folder" -- \
  "$bin" sim record tiny.yaml --out "$work/tiny.yaml" "${size[@]}"

# An existing run is not recorded over without --force; with it, the new run replaces the old
# one as a whole: no old right/ images beside new left/ ones for teach to pair.
refused 1 "$work/run" "not empty" "--force" -- "$bin" sim record tiny.yaml --out "$work/run" \
  "${size[@]}" --seed 2
refused 1 "$work/rep" "not empty" "--force" -- "$bin" repeat run --map map.rmap --out "$work/rep"
refused 1 "$work/imported" "not empty" -- "$bin" import kitti kitti --out "$work/imported"
cp -a run old
"$bin" -q sim record tiny.yaml --out old "${size[@]}" --seed 2 --no-right --force >/dev/null ||
  fail "record --force over an existing run"
[ ! -e old/right ] || fail "the old run's right/ images were left beside the new left/ ones"
cmp -s old/frames.csv run/frames.csv && fail "record --force did not replace frames.csv"
refused 1 "right" -- "$bin" teach old --out "$work/old.rmap"
# --force replaces only what Retrace wrote: not a folder of someone's files, and a recording
# only by another recording (a repeat's output or a closed loop's would destroy the drive).
mkdir -p mine/sub && echo "years of work" > mine/thesis.tex
refused 1 "$work/mine" "no Retrace command wrote it" -- "$bin" repeat run --map map.rmap \
  --out "$work/mine" --force
refused 1 "$work/mine" "no Retrace command wrote it" -- "$bin" sim record tiny.yaml \
  --out "$work/mine" "${size[@]}" --force
refused 1 "$work/run" "holds a recording" -- "$bin" repeat old --map map.rmap --out "$work/run" \
  --force
refused 1 "$work/run" "holds a recording" -- "$bin" sim tiny.yaml --out "$work/run" "${size[@]}" \
  --force
refused 1 "the current folder" -- bash -c 'cd "$0" && "$1" repeat ../run --map ../map.rmap \
  --out . --force' "$work/rep" "$bin"
# A file output replaces only a file of its own type, and never a file of a recording (teach's
# --out given another run's frames.csv, a plot given one of its images).
echo "years of work" > mine/notes.txt
refused 1 "$work/mine/notes.txt" "not a Retrace map" -- "$bin" teach run --out "$work/mine/notes.txt"
refused 1 "part of the recording $work/old" -- "$bin" teach run --out "$work/old/frames.csv"
refused 1 "part of the recording $work/old" -- "$bin" map plot map.rmap \
  --out "$work/old/left/000000.png"
refused 1 "not a Retrace vocabulary" -- "$bin" vocab train run/left --out "$work/map.rmap"
refused 1 "not a PNG image" -- "$bin" map plot map.rmap --out "$work/mine/notes.txt"
[ -f old/.retrace-output ] || fail "a recorded run does not carry .retrace-output"
# An empty folder is no data: no --force needed.
mkdir empty
"$bin" -q repeat run --map map.rmap --out empty >/dev/null && [ -s empty/frames.csv ] ||
  fail "repeat into an empty folder"
no_leftovers

# A full disk part-way through leaves the previous output byte-identical and nothing else.
refused 1 "$work/run" -- "${full_disk[@]}" 64 "$bin" -q sim record tiny.yaml --out "$work/run" \
  "${size[@]}" --seed 3 --force
refused 1 "$work/rep/plot.png" "File too large" -- "${full_disk[@]}" 16 "$bin" -q repeat run \
  --map map.rmap --out "$work/rep" --force
refused 1 "$work/map.rmap" "File too large" -- "${full_disk[@]}" 16 "$bin" -q teach run \
  --out "$work/map.rmap"
refused 1 "$work/imported/left/000000.png" -- "${full_disk[@]}" 4 "$bin" -q import kitti kitti \
  --out "$work/imported" --force
# An import that fails after writing images (a right image cut short after its header, copied,
# then unreadable for visual odometry) leaves no half-written run directory, and the one it was
# to replace as it was.
cp -a kitti badkitti && head -c 100 kitti/image_1/000000.png > badkitti/image_1/000010.png
refused 1 "000010.png" "$work/imp" -- "$bin" import kitti badkitti --out "$work/imp" --odometry vo
refused 1 "000010.png" "$work/imported" -- "$bin" import kitti badkitti --out "$work/imported" \
  --odometry vo --force
# A teach that fails leaves no folder it made for its output.
refused 1 "kitti/calibration.json" -- "$bin" teach kitti --out "$work/new/deeper/map.rmap"
no_leftovers

# The bench records its settings and refuses to resume with others (here: a first bench whose
# run fails at once, no display for rendering; the bench itself completes).
EGL_PLATFORM=x11 DISPLAY= "$bin" -q bench --scenarios tiny.yaml --methods ours --seeds 1 \
  --width 160 --height 120 --out bench >/dev/null || fail "bench"
[ -s bench/bench.json ] && [ -s bench/results.md ] && [ -s bench/tiny/ours/seed1/log.txt ] ||
  fail "bench wrote $(find bench)"
refused 1 "--width 640 here, 160 there" "$work/bench/bench.json" -- \
  "$bin" bench --scenarios tiny.yaml --methods ours --seeds 1 --out "$work/bench"
refused 1 "--methods ours,single-goal here, ours there" -- "$bin" bench --scenarios tiny.yaml \
  --methods ours,single-goal --seeds 1 --width 160 --height 120 --out "$work/bench"
refused 1 "--seeds 2 here, 1 there" -- "$bin" bench --scenarios tiny.yaml --methods ours \
  --seeds 2 --width 160 --height 120 --out "$work/bench"
refused 1 "$work/rep" "has no bench.json" -- "$bin" bench --scenarios tiny.yaml --out "$work/rep"
# --config goes to every run and is one of the settings; a bad one fails before the first run.
printf 'repeat:\n  localizer:\n    max_correction_m: 0.5\n' > budget.yaml
printf 'repeat:\n  localizer:\n    max_corection_m: 0.5\n' > typo.yaml
refused 1 "--config: a config here, none there" -- "$bin" bench --scenarios tiny.yaml \
  --methods ours --seeds 1 --width 160 --height 120 --config budget.yaml --out "$work/bench"
refused 1 "did you mean 'repeat.localizer.max_correction_m'" -- "$bin" bench \
  --scenarios tiny.yaml --config typo.yaml --out "$work/typo"
[ ! -e "$work/typo" ] || fail "a bench with a bad config left $work/typo"
EGL_PLATFORM=x11 DISPLAY= "$bin" bench --scenarios tiny.yaml --methods ours --seeds 1 \
  --width 160 --height 120 --config budget.yaml --out with-config >/dev/null 2>&1 ||
  fail "bench --config"
grep -q 'max_correction_m: 0.5' with-config/bench.json || fail "bench.json lacks the config"
EGL_PLATFORM=x11 DISPLAY= "$bin" -q bench --scenarios tiny.yaml --methods ours --seeds 1 \
  --out bench --force >/dev/null || fail "bench --force"
grep -q '"width": 640' bench/bench.json || fail "bench --force did not start afresh"
no_leftovers

# What killed commands left is removed by the next command writing beside it: temporaries of
# processes no longer running, and a run set aside by a replacement killed before the new one
# arrived is put back. A running process's temporary stays.
dead=999999999
mkdir -p ".run.retrace-tmp-$dead-0000beef/left" ".gone.retrace-old-$dead-00000001"
echo partial > ".run.retrace-tmp-$dead-0000beef/left/000000.png"
echo "old run" > ".gone.retrace-old-$dead-00000001/frames.csv"
echo half > ".map.rmap.retrace-tmp-$dead-00000002"
echo half > ".map.rmap.tmp12345"
sleep 120 &
live=$!
echo busy > ".busy.retrace-tmp-$live-00000003"
"$bin" -q teach run --out map.rmap >/dev/null || fail "teach over stale temporaries"
kill "$live"
[ -f ".busy.retrace-tmp-$live-00000003" ] || fail "a running process's temporary was removed"
rm ".busy.retrace-tmp-$live-00000003"
[ "$(cat gone/frames.csv 2>/dev/null)" = "old run" ] || fail "the set-aside run was not put back"
[ -e .map.rmap.tmp12345 ] && fail "an earlier version's temporary was left"
no_leftovers
echo "cli outputs: all checks passed"
