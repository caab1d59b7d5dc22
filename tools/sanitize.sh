#!/usr/bin/env bash
# Builds splinevdb with AddressSanitizer + UndefinedBehaviorSanitizer (-DSPLINEVDB_SANITIZE=ON,
# RelWithDebInfo) in a second build directory and runs the fast unit-test programs under them.
# Usage: tools/sanitize.sh [test program names...]
#   build directory: $SPLINEVDB_ASAN_BUILD_DIR or ./build-asan
#   default programs: sample coeff read grid io write pipeline shade probe march
# Any ASan/UBSan report fails the run (halt_on_error); the closing line is CTest's summary.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/install-deps.sh"
build=${SPLINEVDB_ASAN_BUILD_DIR:-$root/build-asan}
mods=("$@")
[ ${#mods[@]} -gt 0 ] || mods=(sample coeff read grid io write pipeline shade probe march)
export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSPLINEVDB_SANITIZE=ON -DSPLINEVDB_BUILD_BENCHMARKS=OFF >/dev/null
targets=()
for m in "${mods[@]}"; do targets+=("test_$m"); done
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"
# Leak checking stays on: a leak report fails the test like any other error.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0${ASAN_EXTRA:+:$ASAN_EXTRA}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
regex="^($(IFS='|'; echo "${mods[*]}"))\\."
cd "$build"
ctest --output-on-failure -j"$(nproc)" --timeout 1200 -R "$regex"
