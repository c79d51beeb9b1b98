#!/usr/bin/env bash
# Every way retrace_node can be stopped mid-repeat leaves the robot commanded to zero: SIGINT,
# SIGTERM, SIGHUP (the terminal or SSH session closing), Ctrl-C on roslaunch, `rosnode kill`, and
# a new node of the same name (the master shuts the old one down). The simulated robot runs free
# (real time) and holds its last command, as many bases do; an independent listener records
# cmd_vel with wall arrival times. For each path:
# a zero arrives at most 0.1 s after the signal, nothing non-zero after it, the last is zero.
# Ctrl-C on roslaunch reaches the node only through roslaunch (it starts nodes in a session of
# their own), whose monitor loop polls every 0.1 s before it passes SIGINT on: that path is
# allowed roslaunch's 0.1 s more (measured 0.009-0.110 s in all).
# Usage: ros_shutdown_paths.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master

# One teach (lock step) gives the map every case repeats on.
teach_map 2 "$out/map.rmap"

# moving LOG: waits until the listener saw 10 non-zero commands (the robot drives).
moving() {
  for _ in $(seq 600); do
    [ "$(awk '$1 == "cmd" && ($3 != 0 || $4 != 0)' "$1" 2>/dev/null | wc -l)" -ge 10 ] && return 0
    sleep 0.1
  done
  fail "the robot never moved (see $1)"
}

# check NAME LOG SIGNAL_TIME
check() {
  /usr/bin/python3 - "$1" "$2" "$3" <<'PY'
import sys
name, log, t_signal = sys.argv[1], sys.argv[2], float(sys.argv[3])
cmds = []
for line in open(log):
    f = line.split()
    if f[0] == "cmd":
        cmds.append((float(f[1]), float(f[2]), float(f[3])))
moving_before = [c for c in cmds if c[0] < t_signal and (c[1] or c[2])]
after = [c for c in cmds if c[0] >= t_signal]
zeros = [c for c in after if not c[1] and not c[2]]
ok = bool(moving_before) and bool(zeros)
if ok:
    first_zero = zeros[0][0]
    later_motion = [c for c in cmds if c[0] >= first_zero and (c[1] or c[2])]
    delay = first_zero - t_signal
    bound = 0.2 if name == "roslaunch" else 0.1  # roslaunch's own poll (see the top)
    ok = delay <= bound and not later_motion and not cmds[-1][1] and not cmds[-1][2]
    print("%-18s first zero %.3f s after the signal, %d zeros after it, %d non-zero, last (%.2f, %.2f)"
          % (name, delay, len(zeros), len(later_motion), cmds[-1][1], cmds[-1][2]))
else:
    print("%-18s moving before: %d, zeros after: %d" % (name, len(moving_before), len(zeros)))
sys.exit(0 if ok else 1)
PY
}

run_case() {
  local name=$1
  local dir="$out/$name"
  mkdir -p "$dir"
  /usr/bin/python3 "$here/cmd_listener.py" "$dir/listener.log" >"$dir/listener.out" 2>&1 &
  local listener=$!
  pids+=($listener)
  wait_for_line "$dir/listener.log" "^ready" 30
  start_robot "$dir/sim_robot.log" hallway --seed 2 "${size[@]}" --skip-teach --free-run
  local robot=$sim
  local target
  if [ "$name" = roslaunch ]; then
    # A job of its own (set -m): background jobs of a script otherwise ignore SIGINT, and Python
    # then never sees Ctrl-C.
    set -m
    ROS_PACKAGE_PATH="$build" roslaunch "$here/../launch/retrace.launch" map_path:="$out/map.rmap" \
      sim:=true >"$dir/node.log" 2>&1 &
    target=$!
    set +m
  elif [ "$name" = sighup ]; then
    # The hang-up as a closing terminal sends it: to a node that does not ignore it (the node
    # leaves an inherited SIG_IGN alone, as under nohup, and this test may run under nohup).
    /usr/bin/python3 -c 'import os, signal, sys
signal.signal(signal.SIGHUP, signal.SIG_DFL)
os.execv(sys.argv[1], sys.argv[1:])' "$build/retrace_node" _map_path:="$out/map.rmap" \
      >"$dir/node.log" 2>&1 &
    target=$!
  else
    "$build/retrace_node" _map_path:="$out/map.rmap" >"$dir/node.log" 2>&1 &
    target=$!
  fi
  pids+=($target)
  moving "$dir/listener.log"
  local t_signal
  t_signal=$(date +%s.%N)
  case $name in
    sigint) kill -INT $target ;;
    sigterm) kill -TERM $target ;;
    sighup) kill -HUP $target ;;
    roslaunch) kill -INT $target ;;
    # The master's request, as `rosnode kill` sends it, and a new node under the same name (its
    # helper prints when it acts, after Python's start-up).
    rosnode-kill | same-name)
      /usr/bin/python3 "$here/stop_node.py" "$([ $name = same-name ] && echo replace || echo kill)" \
        /retrace_node >"$dir/stop_node.log" 2>&1 &
      local stopper=$!
      wait_for_line "$dir/stop_node.log" "^signal" 30
      t_signal=$(awk '/^signal/ {print $2}' "$dir/stop_node.log") ;;
  esac
  sleep 2.5
  if [ $name = same-name ]; then
    # The signal is the master's request reaching the old node (the new node's registration
    # before it is the master's and rospy's time): its wall stamp in the node's log.
    t_signal=$(sed -nE 's/.*\[([0-9]+\.[0-9]+)(, [0-9.]+)?\]: shutdown requested.*/\1/p' "$dir/node.log" | head -1)
    [ -n "$t_signal" ] || fail "same-name: the node never got the master's shutdown request"
  fi
  check "$name" "$dir/listener.log" "$t_signal" || { tail -5 "$dir/node.log"; fail "$name"; }
  grep -q "stopping the robot" "$dir/node.log" || fail "$name: the node did not say it stopped the robot"
  kill -INT $robot $listener ${stopper:-} 2>/dev/null || true
  wait $target 2>/dev/null || true
  wait $robot $listener 2>/dev/null || true
}

for c in sigint sigterm sighup rosnode-kill same-name roslaunch; do run_case $c; done
echo "PASS"
