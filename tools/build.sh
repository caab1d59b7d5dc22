#!/usr/bin/env bash
# Installs the Debian packages splinevdb needs, then configures and builds it (Release).
# Usage: tools/build.sh [extra cmake args]   (build directory: $SPLINEVDB_BUILD_DIR or ./build)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/install-deps.sh"
build=${SPLINEVDB_BUILD_DIR:-$root/build}
# ccache: rewrite absolute paths under the checkout so that fresh clones elsewhere hit the cache
export CCACHE_BASEDIR="$root" CCACHE_NOHASHDIR=1
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
