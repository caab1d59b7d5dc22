#!/usr/bin/env bash
# Renders `vdb_tool -sphere d=256` with vdb_render and with `splinevdb render` (bspline-interp + analytic)
# from the same camera at the same resolution, and prints both wall times from this one run.
# Usage: tools/compare_vdb_render.sh [SPLINEVDB_BINARY] [WORKDIR]
set -euo pipefail
bin=${1:-${SPLINEVDB_BUILD_DIR:-$(cd "$(dirname "$0")/.." && pwd)/build}/splinevdb}
work=${2:-$(mktemp -d)}
mkdir -p "$work"
vdb_tool -quiet -sphere d=256 r=1 -write "$work/sphere256.vdb" >/dev/null
cam_vr="-translate 0,0,3 -lookat 0,0,0 -up 0,1,0 -fov 40 -res 1024x1024"
cam_sv="--eye 0,0,3 --lookat 0,0,0 --up 0,1,0 --fov 40 --res 1024x1024"
# The machine may be shared: wall and CPU (user+sys) times of each whole process, from this one run.
tf='%e s wall, %U+%S s CPU'
vr=$( { /usr/bin/time -f "$tf" vdb_render "$work/sphere256.vdb" "$work/vdb_render.exr" $cam_vr -shader diffuse >/dev/null; } 2>&1 | tail -1)
sv=$( { /usr/bin/time -f "$tf" "$bin" render "$work/sphere256.vdb" "$work/splinevdb.png" $cam_sv -q; } 2>&1 | tail -1)
# The phase breakdown from a second run: --stats also counts the leaves a full build would make
# (a topology dilation that is not part of the render), so it is not the timed run.
"$bin" render "$work/sphere256.vdb" "$work/splinevdb_stats.png" $cam_sv --stats -q 2>"$work/splinevdb_stats.txt"
grep -E '^(coefficients|skip mask|rays|total|load)' "$work/splinevdb_stats.txt" | sed 's/^/  splinevdb --stats run: /'
echo "vdb_render (diffuse):                       $vr"
echo "splinevdb render (bspline-interp+analytic): $sv"
echo "images in $work"
