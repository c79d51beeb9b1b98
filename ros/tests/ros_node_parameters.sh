#!/usr/bin/env bash
# retrace_node maps its private parameters onto the config keys: a known nested key is applied
# and printed, an unknown, mistyped or out-of-range one stops the node (exit 2) with the parameter
# named.
# Usage: ros_node_parameters.sh BUILD_DIR OUT_DIR
set -euo pipefail
source "$(dirname "$0")/ros_env.sh" "$1" "$2"
start_master
fail() { echo "FAIL: $1"; cat "$out/node.log"; exit 1; }

# Each case on its own node name: parameters stay on the master after a node exits.
status=0
timeout 20 "$build/retrace_node" __name:=unknown_key _repeat/planner/no_such_key:=1 >"$out/node.log" 2>&1 || status=$?
[ $status -eq 2 ] || fail "unknown parameter: exit $status, expected 2"
grep -q "unknown parameter(s): /unknown_key/repeat/planner/no_such_key" "$out/node.log" || fail "unknown parameter not named"

# A typo gets the closest key suggested, as the CLI's config files do.
status=0
timeout 20 "$build/retrace_node" __name:=typo _repeat/planner/sped:=0.2 >"$out/node.log" 2>&1 || status=$?
[ $status -eq 2 ] || fail "typo parameter: exit $status, expected 2"
grep -q "did you mean '/typo/repeat/planner/speed'" "$out/node.log" || fail "no closest key suggested"

status=0
timeout 20 "$build/retrace_node" __name:=mistyped _scan_timeout_s:=soon >"$out/node.log" 2>&1 || status=$?
[ $status -eq 2 ] || fail "mistyped parameter: exit $status, expected 2"
grep -qE "bad value for 'scan_timeout_s'|'scan_timeout_s' must be a number" "$out/node.log" || fail "mistyped parameter not named"

status=0
timeout 20 "$build/retrace_node" __name:=out_of_range _repeat/planner/max_accel:=-1 >"$out/node.log" 2>&1 || status=$?
[ $status -eq 2 ] || fail "out-of-range parameter: exit $status, expected 2"
grep -q "'repeat.planner.max_accel' must be in \[0.01, 100\], not -1" "$out/node.log" ||
  fail "out-of-range parameter not named with its range"

# A valid nested key is applied: the printed config shows it.
timeout -s INT 8 "$build/retrace_node" __name:=valid _repeat/planner/speed:=0.123 _scan_timeout_s:=0.4 >"$out/node.log" 2>&1 || true
grep -q "speed: 0.123" "$out/node.log" || fail "repeat/planner/speed not applied"
grep -q "scan_timeout_s: 0.4" "$out/node.log" || fail "scan_timeout_s not applied"
grep -q "ready: services" "$out/node.log" || fail "node did not start with valid parameters"
echo "PASS"
