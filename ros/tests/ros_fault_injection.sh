#!/usr/bin/env bash
# Faults of a robot's drivers and clock, one at a time, during one free-running repeat (the
# simulated robot publishes in real time and never waits for the node, as a robot): each sensor
# silenced, bursts stamped an hour ahead then silence, /clock stopped, scans with senseless limits
# or only NaN, unusable images, a zero camera projection, drivers that repeat their last scan,
# image or odometry pose with fresh stamps, a covered lens (black images from a healthy driver),
# each for 2 s (after frozen odometry, held until the
# repeat is restarted, the robot calls repeat/stop and repeat/start). For each: a zero command
# within 0.5 s of the sensor's last good message (0.8 s for the stopped clock, whose timeout is
# 0.5 s; for the frozen ones, see frozen_bound, under 0.4 m driven in all) held until the fault
# ends,
# the robot still once braked (under 1 cm from 0.8 s after the zero to the fault's end), the
# reason on diagnostics and on /rosout; the repeat resumes and arrives. The
# laser stamps its scans at their start (0.1 s before the frame, as most lidar drivers do): over
# the whole repeat no stop for staleness outside the faults.
# Then sim time without any /clock: repeat/start is refused, naming the clock.
# Usage: ros_fault_injection.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master

teach_map 6 "$out/map.rmap"

start_listener "$out/listener.log"
faults=()
at=3
for kind in scan-silence odom-silence image-silence scan-future odom-future clock-stop \
            scan-bad-limits scan-nan image-encoding image-short camera-info-zero-p \
            scan-frozen image-frozen odom-frozen image-covered; do
  faults+=("$kind@$at+2")
  at=$(python3 -c "print($at + 3.5)")
done
args=()
for f in "${faults[@]}"; do args+=(--fault "$f"); done
start_robot "$out/sim_robot.log" hallway --seed 6 "${size[@]}" --skip-teach --free-run \
  --scan-stamp-lag 0.1 "${args[@]}" --out "$out/ros"
start_node "$out/node.log" _map_path:="$out/map.rmap"
status=0
wait $sim || status=$?
grep -E "SUCCESS|FAILURE|end-point|fault|staleness" "$out/sim_robot.log" || true
[ $status -eq 0 ] || { tail -20 "$out/node.log"; fail "the repeat with faults did not arrive (exit $status)"; }

/usr/bin/python3 - "$out/ros/report.json" "$out/listener.log" <<'PY' || fail "see above"
import json, sys
r = json.load(open(sys.argv[1]))
rosout = [l for l in open(sys.argv[2]) if l.startswith("rosout")]
expected = {  # fault -> what the node must say (diagnostics and /rosout)
    "scan-silence": "laser scan stale", "odom-silence": "odometry stale",
    "image-silence": "camera images stale", "scan-future": "in the future",
    "odom-future": "in the future",
    # the sensors go on stamping simulated time: also ahead of the stopped clock
    "clock-stop": ("has not advanced", "in the future"),
    "scan-bad-limits": "must be below 'range_max'", "scan-nan": "beams valid",
    "image-encoding": "degraded", "image-short": "degraded", "camera-info-zero-p": "all zero",
    "scan-frozen": "the same scan", "image-frozen": "the same image",
    "odom-frozen": "does not follow the commands", "image-covered": "camera shows nothing"}
# Frozen content is old once the robot moved 0.1 m on it (0.3 s at 0.35 m/s), images then
# unusable for image_timeout_s (0.4 s); frozen odometry once 0.2 m were commanded (0.6 s); a
# covered camera once its images showed nothing for blank_image_timeout_s (0.5 s).
frozen_bound = {"scan-frozen": 0.8, "image-frozen": 1.2, "odom-frozen": 1.0, "image-covered": 0.8}
ok = True
for f in r["faults"]:
    # Faults are timed from the first message that did not come; the last real one came a frame
    # (0.1 s) before: a silenced sensor must be stopped for within 0.5 s of its last message.
    silence = f["kind"].endswith("-silence") or f["kind"].endswith("-future")
    bound = 0.8 if f["kind"] == "clock-stop" else 0.4 if silence else 0.5
    bound = frozen_bound.get(f["kind"], bound)
    said = expected[f["kind"]]
    said = said if isinstance(said, tuple) else (said,)
    on_rosout = any(x in l for x in said for l in rosout)
    good = (0 <= f["zero_after_s"] <= bound and 0 <= f["moved_after_zero_m"] < 0.01
            and any(x in f["why"] for x in said) and on_rosout)
    # Driving blind on a frozen sensor: at most 0.4 m in all before standing.
    good &= f["kind"] not in frozen_bound or f["moved_during_m"] < 0.4
    ok &= good
    print("%s %-19s zero after %.3f s (<= %.1f), moved %.3f m after, %.3f m in all, rosout %s, "
          "diagnostics: %s" % ("ok  " if good else "FAIL", f["kind"], f["zero_after_s"], bound,
                               f["moved_after_zero_m"], f["moved_during_m"], on_rosout, f["why"]))
print("staleness stops outside the faults: %d (stops in all: %d)" % (r["stale_stops"], r["zero_switches"]))
ok &= r["stale_stops"] == 0 and r["arrived"] and r["collisions"] == 0
print("arrived %s, %d contacts, end-point error %.3f m" % (r["arrived"], r["collisions"], r["endpoint_error_m"]))
sys.exit(0 if ok else 1)
PY

# Sim time with nothing publishing /clock: the repeat must not start.
kill -INT "${pids[@]:1}" 2>/dev/null || true
sleep 1
rosparam set /use_sim_time true
"$build/retrace_node" __name:=no_clock _map_path:="$out/map.rmap" >"$out/no-clock.log" 2>&1 &
pids+=($!)
wait_for_line "$out/no-clock.log" "ready: services" 30
reply=$(rosservice call /no_clock/repeat/start 2>&1 || true)
echo "repeat/start without /clock: $(echo "$reply" | tr '\n' ' ')"
echo "$reply" | grep -q "success: False" || fail "repeat/start was accepted without /clock"
echo "$reply" | grep -q "/clock" || fail "the refusal does not name the clock"
echo "PASS"
