#!/usr/bin/env bash
# Renders `vdb_tool -sphere d=256` with vdb_render and with `splinevdb render` (bspline-interp + analytic)
# from the same camera at the same resolution, in alternated runs; prints both medians, their ratio
# and the phases of one --stats run.
# Usage: tools/compare_vdb_render.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 5]
set -euo pipefail
bin=${1:-${SPLINEVDB_BUILD_DIR:-$(cd "$(dirname "$0")/.." && pwd)/build}/splinevdb}
work=${2:-$(mktemp -d)}
mkdir -p "$work"
vdb_tool -quiet -sphere d=256 r=1 -write "$work/sphere256.vdb" >/dev/null
cam_vr="-translate 0,0,3 -lookat 0,0,0 -up 0,1,0 -fov 40 -res 1024x1024"
cam_sv="--eye 0,0,3 --lookat 0,0,0 --up 0,1,0 --fov 40 --res 1024x1024"
# The machine may be shared: alternated runs of both whole processes, medians and their ratio.
runs=${3:-5}
source "$(dirname "$0")/timing.sh"
vr=() sv=()
for ((i = 0; i < runs; i++)); do
  vr+=("$(secs vdb_render "$work/sphere256.vdb" "$work/vdb_render.exr" $cam_vr -shader diffuse)")
  sv+=("$(secs "$bin" render "$work/sphere256.vdb" "$work/splinevdb.png" $cam_sv -q)")
done
mvr=$(median "${vr[@]}") msv=$(median "${sv[@]}")
"$bin" render "$work/sphere256.vdb" "$work/splinevdb_stats.png" $cam_sv --stats -q 2>"$work/splinevdb_stats.txt"
sed -n '/phases/,$p' "$work/splinevdb_stats.txt" | sed 's/^/  splinevdb --stats: /'
printf 'vdb_render (diffuse), median of %d:                       %.3f s  (%s)\n' "$runs" "$mvr" "${vr[*]}"
printf 'splinevdb render (bspline-interp+analytic), median of %d: %.3f s  (%s)\n' "$runs" "$msv" "${sv[*]}"
printf 'splinevdb / vdb_render: %.2fx (goal <= 0.75)\n' "$(echo "$msv / $mvr" | bc -l)"
echo "images in $work"
