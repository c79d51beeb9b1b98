#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite.
# Usage: scripts/test.sh [--sanitize] [-- CTEST_ARGS...]   (e.g. `-- -LE slow`: without the tests
# labelled slow)
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=build
setup_args=(--all)
while [ $# -gt 0 ]; do
  case "$1" in
    --sanitize) build_dir=build-asan; setup_args+=(--sanitize) ;;
    --) shift; break ;;
    *) echo "test.sh: unknown argument '$1' (usage: scripts/test.sh [--sanitize] [-- CTEST_ARGS...])" >&2; exit 2 ;;
  esac
  shift
done
scripts/setup.sh "${setup_args[@]}"
export EGL_PLATFORM=${EGL_PLATFORM:-surfaceless}
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)" "$@"
