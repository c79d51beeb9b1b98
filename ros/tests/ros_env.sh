# Sourced by the ROS tests: a private ROS master, process cleanup, a JSON field reader.
# Usage: source ros_env.sh BUILD_DIR OUT_DIR
build=$1
out=$2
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
