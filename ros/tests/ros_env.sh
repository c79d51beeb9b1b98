# Sourced by the ROS tests: a private ROS master, process cleanup, a JSON field reader, the
# robot, node and teach helpers.
# Usage: source ros_env.sh BUILD_DIR OUT_DIR
build=$1
out=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)  # the tests' folder (listener scripts)
size=(--width 320 --height 240)                      # every ROS test renders at this size
fail() { echo "FAIL: $1"; exit 1; }
rm -rf "$out"
mkdir -p "$out"
# A private master on a free port, so that tests never meet another ROS graph on this machine.
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1 ROS_HOME="$out/ros_home"
export ROSCONSOLE_STDOUT_LINE_BUFFERED=1 EGL_PLATFORM=surfaceless
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  sleep 0.5
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

start_master() {
  rosmaster --core -p "$port" >"$out/master.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do
    (echo >/dev/tcp/127.0.0.1/"$port") 2>/dev/null && return 0
    sleep 0.1
  done
  echo "rosmaster did not start (see $out/master.log)" >&2
  exit 1
}

# wait_for_line FILE TEXT SECONDS
wait_for_line() {
  for _ in $(seq $(($3 * 10))); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    sleep 0.1
  done
  echo "timed out waiting for '$2' in $1" >&2
  tail -20 "$1" >&2
  exit 1
}

# json FILE EXPRESSION: python expression on the parsed report `r`
json() {
  python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print($2)" "$1"
}

# start_robot LOG ARGS...: retrace_sim_robot ARGS in the background (its pid in $sim), once it has
# set /use_sim_time (a node started later runs on its clock; it restores the old value at exit).
start_robot() {
  local log=$1
  shift
  "$build/retrace_sim_robot" "$@" >"$log" 2>&1 &
  sim=$!
  pids+=($sim)
  wait_for_line "$log" "publishing /clock" 60
}

# start_node LOG ARGS...: retrace_node ARGS in the background (its pid in $node).
start_node() {
  local log=$1
  shift
  "$build/retrace_node" "$@" >"$log" 2>&1 &
  node=$!
  pids+=($node)
}

# start_listener LOG: records cmd_vel and /rosout with wall arrival times into LOG (cmd_listener.py)
# and waits until it listens.
start_listener() {
  /usr/bin/python3 "$here/cmd_listener.py" "$1" >"${1%.log}.out" 2>&1 &
  pids+=($!)
  wait_for_line "$1" "^ready" 30
}

# teach_map SEED MAP: teaches the hallway (320x240, lock step) into MAP; the repeat after it
# ends a second after its scans are dropped.
teach_map() {
  start_robot "$out/teach.log" hallway --seed "$1" "${size[@]}" --drop-scan-at 0.5 \
    --out "$out/teach"
  start_node "$out/teach-node.log" _map_path:="$2"
  wait $sim || fail "the teach run failed: $(tail -5 "$out/teach.log")"
  kill -INT $node
  wait $node || true
  [ -s "$2" ] || fail "no map taught"
}
