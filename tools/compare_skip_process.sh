#!/usr/bin/env bash
# Whole-process time of the default render (empty-space skipping) against --no-skip, at 384^2, on
# the Houdini smoke (dvr) and the level-set sphere (iso) of ../shared/data, in alternated runs;
# prints the medians and their ratio, and checks that both images are identical.
# Usage: tools/compare_skip_process.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 5]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-${SPLINEVDB_BUILD_DIR:-$root/build}/splinevdb}
work=${2:-$(mktemp -d)}
runs=${3:-5}
data=${SPLINEVDB_SHARED_DATA:-$root/../shared/data}
if [ ! -f "$data/smoke_houdini_half.vdb" ]; then echo "compare_skip_process: $data is absent: nothing to compare"; exit 0; fi
mkdir -p "$work"
secs() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null 2>&1; t1=$(date +%s.%N); echo "$t1 - $t0" | bc -l; }
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
while IFS='|' read -r name file opts; do
  sk=() ns=()
  for ((i = 0; i < runs; i++)); do
    sk+=("$(secs "$bin" render "$data/$file" "$work/skip.png" --res 384x384 -q $opts)")
    ns+=("$(secs "$bin" render "$data/$file" "$work/noskip.png" --res 384x384 -q --no-skip $opts)")
  done
  cmp -s "$work/skip.png" "$work/noskip.png" && same=identical || same=DIFFERENT
  ms=$(median "${sk[@]}") mn=$(median "${ns[@]}")
  printf '%-28s skip %.3f s   --no-skip %.3f s   %.2fx (goal >= 3)   images %s\n' "$name" "$ms" "$mn" \
    "$(echo "$mn / $ms" | bc -l)" "$same"
done <<LIST
smoke dvr (fog TF)|smoke_houdini_half.vdb|
sphere level set iso|sphere_levelset.vdb|--mode iso
LIST
