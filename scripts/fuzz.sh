#!/usr/bin/env bash
# Builds the libFuzzer targets (clang-14, ASan+UBSan) into build-fuzz/ and runs each reader's
# fuzzer for SECONDS (default 60), one after the other. Not part of CI. Crashing inputs land in
# build-fuzz/crashes/TARGET/; copy them into tests/fuzz_regressions/TARGET/ once fixed.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (targets: map vocabulary scenario run_dir)
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in
  -h|--help) sed -n 2,5p "$0"; exit 0 ;;
esac
seconds="${1:-60}"
[[ "$seconds" =~ ^[1-9][0-9]*$ ]] ||
  { echo "fuzz.sh: SECONDS must be a positive whole number, not '$seconds' (try --help)" >&2; exit 2; }
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(map vocabulary scenario run_dir)

packages=(clang-14 libclang-rt-14-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DRETRACE_BUILD_FUZZ=ON -DRETRACE_BUILD_TESTS=OFF -DRETRACE_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
fuzz_bins=()
for t in "${targets[@]}"; do fuzz_bins+=("fuzz_$t"); done
cmake --build build-fuzz -j 2 --target fuzz_make_seeds "${fuzz_bins[@]}"

build-fuzz/fuzz/fuzz_make_seeds build-fuzz/seeds
export ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1
export UBSAN_OPTIONS=print_stacktrace=1
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t
  mkdir -p "$corpus" "build-fuzz/crashes/$t"
  # Seeds and kept regression inputs (a target may have none yet: libFuzzer stops at a missing
  # folder).
  inputs=(build-fuzz/seeds/"$t")
  [ -d tests/fuzz_regressions/"$t" ] && inputs+=(tests/fuzz_regressions/"$t")
  echo "== fuzz_$t for ${seconds}s"
  build-fuzz/fuzz/fuzz_"$t" "$corpus" "${inputs[@]}" \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
    -artifact_prefix="build-fuzz/crashes/$t/" -print_final_stats=1 2>&1 |
    tee "build-fuzz/fuzz_$t.log" | grep -E "^#[0-9]+[[:space:]]+(INITED|DONE|pulse)|ERROR|SUMMARY|stat::" || true
done
