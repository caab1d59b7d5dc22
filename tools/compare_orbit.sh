#!/usr/bin/env bash
# Per-frame cost of an animation rendered in one process (`render --orbit 36`, which builds the
# grid, coefficients and skip mask once) against one whole process per frame, on the 512x256x256
# stent CT (tools/make_ct_data.py) at 512^2, iso 500 and dvr ct-skin-bone. Prints the medians, the
# ratio (goal <= 1/3) and the phases of one `--orbit --stats` run.
# Usage: tools/compare_orbit.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 3]
set -euo pipefail
default_runs=3
source "$(dirname "$0")/timing.sh"
setup_bench "$@"
frames=36
$py "$root/tools/make_ct_data.py" "$work"
"$bin" convert "$work/stent2x.npy" "$work/ct.vdb" --tolerance 1e-3 -q
cam="--eye 128,-700,256 --lookat 128,128,256 --up 0,0,1 --fov 40 --res 512x512 -q"
# The eyes of frames 0, 9, 18 and 27 of the orbit (the eye turned about z through the look-at point).
eyes=(128,-700,256 956,128,256 128,956,256 -700,128,256)
for mode in "iso --mode iso --iso 500" "dvr --mode dvr --tf ct-skin-bone"; do
  set -- $mode
  label=$1; shift
  orbit=() single=()
  for ((i = 0; i < runs; i++)); do
    orbit+=("$(secs "$bin" render "$work/ct.vdb" "$work/turn.png" "$@" $cam --orbit $frames)")
    e=${eyes[$((i % ${#eyes[@]}))]}
    single+=("$(secs "$bin" render "$work/ct.vdb" "$work/single.png" "$@" ${cam/--eye 128,-700,256/--eye $e})")
  done
  mo=$(median "${orbit[@]}") ms=$(median "${single[@]}")
  printf '%-4s --orbit %d: %.2f s = %.3f s per frame; one process per frame: %.3f s; ratio %.3f (goal <= 0.333)\n' \
    "$label" "$frames" "$mo" "$(echo "$mo / $frames" | bc -l)" "$ms" "$(echo "$mo / $frames / $ms" | bc -l)"
  "$bin" render "$work/ct.vdb" "$work/turn.png" "$@" $cam --orbit $frames --stats 2>&1 \
    | grep -E '^(frames:|  )' | sed "s/^/  $label --stats: /"
done
