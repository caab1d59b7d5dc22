#!/usr/bin/env bash
# Whole-process time of `splinevdb convert --coefficients` against scipy's
# spline_filter(order=3, mode='mirror', output=float32) of the same array as a whole Python process,
# on a dense 192^3 float32 volume and on the 512x256x256 stent CT (tools/make_ct_data.py), in
# alternated runs; prints each median, the ratio, and the phases of one `convert --stats` run.
# Usage: tools/compare_convert.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 3]
set -euo pipefail
default_runs=3
source "$(dirname "$0")/timing.sh"
setup_bench "$@"
$py "$root/tools/make_ct_data.py" "$work"
for vol in dense192 stent2x; do
  f=$work/$vol.npy
  sv=() sp=()
  for ((i = 0; i < runs; i++)); do
    sp+=("$(secs $py -c "import numpy as np, scipy.ndimage as nd; a = np.load('$f'); nd.spline_filter(a, order=3, mode='mirror', output=np.float32)")")
    sv+=("$(secs "$bin" convert "$f" "$work/$vol.vdb" --coefficients -q)")
  done
  msp=$(median "${sp[@]}") msv=$(median "${sv[@]}")
  printf '%-9s scipy spline_filter: %.2f s   splinevdb convert --coefficients: %.2f s   scipy/splinevdb: %.2fx (goal >= 2)\n' \
    "$vol" "$msp" "$msv" "$(echo "$msp / $msv" | bc -l)"
  "$bin" convert "$f" "$work/$vol.vdb" --coefficients --stats -q 2>&1 | sed 's/^/  --stats: /'
done
