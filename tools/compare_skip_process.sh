#!/usr/bin/env bash
# Whole-process time of the default render (empty-space skipping) against --no-skip, at 384^2, on
# the Houdini smoke (dvr) and the level-set sphere (iso) of ../shared/data, in alternated runs;
# prints the medians and their ratio, and checks that both images are identical.
# Usage: tools/compare_skip_process.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 5]
set -euo pipefail
default_runs=5
source "$(dirname "$0")/timing.sh"
setup_bench "$@"
data=${SPLINEVDB_SHARED_DATA:-$root/../shared/data}
if [ ! -f "$data/smoke_houdini_half.vdb" ]; then echo "compare_skip_process: $data is absent: nothing to compare"; exit 0; fi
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
