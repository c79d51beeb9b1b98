#!/usr/bin/env bash
# Bad command lines and input files as a user gives them: each gets a clear error and the right
# exit code, early, without a crash, a hang or leftovers. Usage: cli_hardening.sh PATH_TO_RETRACE
set -u
bin="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
# expect CODE PATTERN CMD...: exit code CODE and PATTERN in the output (stdin closed: no hang).
expect() {
  local code="$1" pattern="$2"
  shift 2
  out=$(timeout 120 "$@" </dev/null 2>&1)
  local rc=$?
  [ "$rc" -eq "$code" ] || fail "exit $rc (want $code): $* -> $out"
  echo "$out" | grep -qi -- "$pattern" || fail "no '$pattern' in: $* -> $out"
}

# Unknown command.
expect 2 "unknown command 'frobnicate'" "$bin" frobnicate

# Seeds and image sizes out of range.
expect 2 "seed must be" "$bin" sim record hallway --out "$work/r" --seed -1
expect 2 "seed must be" "$bin" sim record hallway --out "$work/r" --seed 99999999999999999999
expect 2 "width" "$bin" sim record hallway --out "$work/r" --width 0 --height -5
expect 2 "width" "$bin" sim hallway --width 100000 --height 100000

# A scale study over a folder without taught pieces says what it expected.
mkdir -p "$work/nopieces"
expect 1 "no piece folders" "$bin" scale "$work/nopieces" --out "$work/scale-out"

# Config typos and values: errors naming the key, before any simulation, no MuJoCo log file.
printf 'widht: 320\n' > typo.yaml
expect 1 "did you mean 'width'" "$bin" sim record hallway --out "$work/r" --config typo.yaml
printf 'width: 0\n' > zero.yaml
expect 1 "'width'" "$bin" sim record hallway --out "$work/r" --config zero.yaml
printf 'teach:\n  keyframe_distanse: 0.3\n' > loop.yaml
expect 1 "did you mean 'teach.keyframe_distance'" "$bin" sim hallway --config loop.yaml
[ -e MUJOCO_LOG.TXT ] && fail "MuJoCo wrote MUJOCO_LOG.TXT into the working directory"
[ -e "$work/r" ] && fail "a refused recording left a run directory"

# Endless or huge drives are refused before driving.
printf 'teach:\n  route: [[0, 0], [9000, 0], [-9000, 0]]\n' > far.yaml
expect 1 "max_route_m" "$bin" sim record far.yaml --out "$work/far"
[ -e "$work/far" ] && fail "a refused recording left a run directory"
printf 'extends: self.yaml\n' > self.yaml
expect 1 "cycle" "$bin" sim record self.yaml --out "$work/self"

# Inputs and outputs checked before long work.
mkdir -p adir
expect 1 "not a regular file" "$bin" sim hallway --vocab adir
expect 1 "map" "$bin" sim hallway --map "$work/missing.rmap"
echo x > plain
expect 1 "output map" "$bin" teach "$work/no-run" --out plain/map.rmap

cat > tiny.yaml <<'YAML'
extends: hallway
teach:
  route: [[0, 0], [0.8, 0]]
YAML
# A recording that fails part-way (here: no display for rendering) leaves no run directory.
expect 1 "EGL" env EGL_PLATFORM=x11 DISPLAY= "$bin" sim record tiny.yaml --out "$work/broken" \
  --width 64 --height 48
[ -e "$work/broken" ] && fail "a failed recording left a half-made run directory"

# A short real recording: -q prints no progress, printed config is exact, plot makes its folder.
printf 'laser_noise_m: 0.015\n' > cfg.yaml
out=$("$bin" sim record tiny.yaml --out "$work/tiny" --width 160 --height 120 --config cfg.yaml \
  </dev/null 2>&1) || fail "record tiny: $out"
echo "$out" | grep -q "laser_noise_m: 0.015$" || fail "printed config is not exact: $out"
out=$("$bin" -q teach "$work/tiny" --out "$work/tiny.rmap" </dev/null 2>&1) || fail "teach: $out"
echo "$out" | grep -Eq "^teach: [0-9]+%" && fail "-q still prints progress: $out"
"$bin" -q map plot "$work/tiny.rmap" --out "$work/new/folder/map.png" >/dev/null ||
  fail "map plot into a missing folder"
[ -s "$work/new/folder/map.png" ] || fail "map plot wrote nothing"
# Importers: a source in another layout, a bad option value, a transform that is not rigid; each
# refused with the folder, option or file named, and nothing written.
mkdir -p not-euroc
expect 1 "mav0/cam0" "$bin" import euroc not-euroc --out "$work/euroc-out"
expect 1 "odometry must be" "$bin" import euroc not-euroc --out "$work/euroc-out" --odometry wheels
expect 1 "T-robot-body" "$bin" import euroc not-euroc --out "$work/euroc-out" \
  --T-robot-body "2 0 0 0 0 1 0 0 0 0 1 0"
expect 1 "no stereo" "$bin" import tum not-euroc --out "$work/tum-out" --odometry vo
[ -e "$work/euroc-out" ] || [ -e "$work/tum-out" ] && fail "a refused import left a run directory"

# Config values out of range: exit 1 naming the key and the allowed range, before any work.
printf 'planner:\n  max_accel: -1\n' > accel.yaml
expect 1 "'planner.max_accel' must be in .0.01, 100., not -1" \
  "$bin" repeat "$work/tiny" --map "$work/tiny.rmap" --out "$work/rep" --config accel.yaml
[ -e "$work/rep" ] && fail "a refused repeat left an output folder"
printf 'detour:\n  carrot_m: 0\n' > carrot.yaml
expect 1 "'detour.carrot_m' must be in" \
  "$bin" repeat "$work/tiny" --map "$work/tiny.rmap" --out "$work/rep" --config carrot.yaml
# A recording whose camera sits 10 cm from where the map was taught with it: refused, both named.
cp -r "$work/tiny" "$work/tiny-moved"
python3 - "$work/tiny-moved/calibration.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["T_robot_camera"][3] -= 0.1
json.dump(c, open(sys.argv[1], "w"))
PY
expect 1 "the camera is mounted 0.100 m and 0.0 deg from where the map was taught" \
  "$bin" repeat "$work/tiny-moved" --map "$work/tiny.rmap" --out "$work/rep"
[ -e "$work/rep" ] && fail "a repeat refused for the camera's mount left an output folder"
echo x > "$work/plain_out"
expect 1 "output folder" "$bin" repeat "$work/tiny" --map "$work/tiny.rmap" --out "$work/plain_out"
printf 'repeat:\n  planner:\n    max_accel: -1\n' > loop_accel.yaml
expect 1 "'repeat.planner.max_accel' must be in" "$bin" sim tiny.yaml --config loop_accel.yaml
printf 'edge_max_error_deg: -1\n' > edge.yaml
expect 1 "'edge_max_error_deg' must be in .0, 180." \
  "$bin" teach "$work/tiny" --out "$work/edge.rmap" --config edge.yaml
echo "cli hardening: all checks passed"
