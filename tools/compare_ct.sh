#!/usr/bin/env bash
# Whole-process render times on the 512x256x256 stent CT (tools/make_ct_data.py) at 1024^2, against
# a whole `pyopenvdb.read` of the same file, in alternated runs: iso 500, dvr ct-skin-bone building
# the coefficients, and dvr reusing the coefficients `convert --coefficients` stored. Prints the
# medians, the ratios against their goals and the phases of one `--stats` run of each.
# Usage: tools/compare_ct.sh [SPLINEVDB_BINARY] [WORKDIR] [RUNS, default 3]
set -euo pipefail
default_runs=3
source "$(dirname "$0")/timing.sh"
setup_bench "$@"
$py "$root/tools/make_ct_data.py" "$work"
"$bin" convert "$work/stent2x.npy" "$work/ct.vdb" --tolerance 1e-3 -q
"$bin" convert "$work/stent2x.npy" "$work/ct_coeff.vdb" --tolerance 1e-3 --coefficients -q
cam="--eye 128,-700,256 --lookat 128,128,256 --up 0,0,1 --fov 40 --res 1024x1024 -q"
rd=() iso=() dvr=() dvrc=()
for ((i = 0; i < runs; i++)); do
  rd+=("$(secs $py -c "import pyopenvdb; pyopenvdb.read('$work/ct.vdb', 'density')")")
  iso+=("$(secs "$bin" render "$work/ct.vdb" "$work/iso.png" --mode iso --iso 500 $cam)")
  dvr+=("$(secs "$bin" render "$work/ct.vdb" "$work/dvr.png" --mode dvr --tf ct-skin-bone $cam)")
  dvrc+=("$(secs "$bin" render "$work/ct_coeff.vdb" "$work/dvr_stored.png" --mode dvr --tf ct-skin-bone $cam)")
done
mrd=$(median "${rd[@]}") miso=$(median "${iso[@]}") mdvr=$(median "${dvr[@]}") mdvrc=$(median "${dvrc[@]}")
printf 'pyopenvdb.read (whole process):        %.2f s\n' "$mrd"
printf 'render iso 500:                        %.2f s = %.2fx the read (goal <= 2)\n' "$miso" "$(echo "$miso / $mrd" | bc -l)"
printf 'render dvr ct-skin-bone:               %.2f s = %.2fx the read (goal <= 3)\n' "$mdvr" "$(echo "$mdvr / $mrd" | bc -l)"
printf 'render dvr, stored coefficients:       %.2f s = %.2fx the built ones (goal <= 1)\n' "$mdvrc" "$(echo "$mdvrc / $mdvr" | bc -l)"
for run in "ct.vdb iso --mode iso --iso 500" "ct.vdb dvr --mode dvr --tf ct-skin-bone" "ct_coeff.vdb dvr-stored --mode dvr --tf ct-skin-bone"; do
  set -- $run
  f=$1 label=$2; shift 2
  "$bin" render "$work/$f" "$work/stats.png" "$@" $cam --stats 2>&1 | grep -vE '^(grid|ray length)' | sed "s/^/  $label --stats: /"
done
echo "images in $work"
