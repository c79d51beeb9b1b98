#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, then configures, builds and runs a program
# outside the project that finds it with find_package(retrace).
# Usage: install_consumer.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build="$1" src="$2"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
[ -f "$work/prefix/lib/cmake/retrace/retraceConfig.cmake" ] || { echo "FAIL: no package config"; exit 1; }
cmake -S "$src/tests/install_consumer" -B "$work/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer" -j 2 >/dev/null
"$work/consumer/consumer"
