#!/usr/bin/env bash
# Empty-space skipping speed-up on the real volumes of ../shared/data (smoke, CT head): renders each
# scene with and without --no-skip at the same settings and prints the tracing times and their ratio
# (from --stats; coefficient build and file I/O excluded, they are identical in both runs).
# Usage: tools/compare_skip.sh [SPLINEVDB_BINARY] [WORKDIR] [RES]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-${SPLINEVDB_BUILD_DIR:-$root/build}/splinevdb}
work=${2:-$(mktemp -d)}
res=${3:-512x512}
data=${SPLINEVDB_SHARED_DATA:-$root/../shared/data}
mkdir -p "$work"
gunzip -c "$data/headsq_int16.raw.gz" > "$work/head.raw"
"$bin" convert "$work/head.raw" "$work/head.vdb" --dims 64,64,93 --type i16 --spacing 3.2,3.2,1.5 -q
trace() { "$bin" render "$@" --res "$res" --stats -q 2>&1 | sed -n 's/^rays: [0-9]* in \([0-9.]*\) s.*samples\/ray \([0-9.]*\).*/\1 \2/p'; }
printf '%-52s %10s %10s %8s %14s\n' scene "skip (s)" "no-skip" speed-up "samples/ray"
while IFS='|' read -r name file opts; do
  read -r ts ss < <(trace "$file" "$work/skip.png" $opts)
  read -r tn sn < <(trace "$file" "$work/noskip.png" $opts --no-skip)
  cmp -s "$work/skip.png" "$work/noskip.png" && same=identical || same=DIFFERENT
  printf '%-52s %10s %10s %7.1fx %6s/%-7s %s\n' "$name" "$ts" "$tn" "$(echo "$tn / $ts" | bc -l)" "$ss" "$sn" "$same"
done <<LIST
smoke dvr (default fog TF)|$data/smoke_houdini_half.vdb|
smoke iso 0.5|$data/smoke_houdini_half.vdb|--mode iso --iso 0.5
CT head dvr (default fog TF)|$work/head.vdb|
CT head dvr ct-bone|$work/head.vdb|--mode dvr --tf ct-bone
CT head iso 1500 (bone)|$work/head.vdb|--mode iso --iso 1500
LIST
