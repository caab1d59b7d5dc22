#!/usr/bin/env bash
# Speed of one build against another on the scenes of compare_vdb_render.sh (sphere d=256),
# compare_skip.sh (smoke, CT head) and compare_ct.sh (stent CT), in alternated runs of both whole
# processes: per scene the medians of the tracing time (--stats "rays: ... in X s") and of the wall
# time, and their ratios NEW / BASE; also checks that both write the same image.
# Usage: tools/compare_builds.sh BASE_BINARY NEW_BINARY [WORKDIR] [RUNS, default 5]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
base=$1 new=$2
work=${3:-$(mktemp -d)}
runs=${4:-5}
data=${SPLINEVDB_SHARED_DATA:-$root/../shared/data}
source "$root/tools/timing.sh"
mkdir -p "$work"
vdb_tool -quiet -sphere d=256 r=1 -write "$work/sphere256.vdb" >/dev/null
gunzip -c "$data/headsq_int16.raw.gz" > "$work/head.raw"
"$base" convert "$work/head.raw" "$work/head.vdb" --dims 64,64,93 --type i16 --spacing 3.2,3.2,1.5 -q
if [ ! -f "$work/stent2x.npy" ]; then /usr/bin/python3 "$root/tools/make_ct_data.py" "$work" >/dev/null; fi
"$base" convert "$work/stent2x.npy" "$work/ct.vdb" --tolerance 1e-3 -q
ctcam="--eye 128,-700,256 --lookat 128,128,256 --up 0,0,1 --fov 40 --res 1024x1024"
# one run: prints "TRACE WALL"
run() {
  local t0 t1 tr
  t0=$(date +%s.%N)
  tr=$("$@" --stats -q 2>&1 | sed -n 's/^rays: [0-9]* in \([0-9.]*\) s.*/\1/p')
  t1=$(date +%s.%N)
  echo "$tr $(echo "$t1 - $t0" | bc -l)"
}
printf '%-34s %9s %9s %7s   %9s %9s %7s  %s\n' scene "base tr" "new tr" ratio "base wall" "new wall" ratio image
while IFS='|' read -r name file opts; do
  bt=() nt=() bw=() nw=()
  for ((i = 0; i < runs; i++)); do
    read -r a b < <(run "$base" render "$file" "$work/base.png" $opts); bt+=("$a"); bw+=("$b")
    read -r a b < <(run "$new" render "$file" "$work/new.png" $opts); nt+=("$a"); nw+=("$b")
  done
  cmp -s "$work/base.png" "$work/new.png" && same=identical || same=DIFFERENT
  mbt=$(median "${bt[@]}") mnt=$(median "${nt[@]}") mbw=$(median "${bw[@]}") mnw=$(median "${nw[@]}")
  printf '%-34s %9.3f %9.3f %7.3f   %9.3f %9.3f %7.3f  %s\n' "$name" "$mbt" "$mnt" "$(echo "$mnt / $mbt" | bc -l)" \
    "$mbw" "$mnw" "$(echo "$mnw / $mbw" | bc -l)" "$same"
done <<LIST
sphere d=256 iso 1024^2|$work/sphere256.vdb|--eye 0,0,3 --lookat 0,0,0 --up 0,1,0 --fov 40 --res 1024x1024
smoke dvr 512^2|$data/smoke_houdini_half.vdb|--res 512x512
smoke dvr no-skip 512^2|$data/smoke_houdini_half.vdb|--res 512x512 --no-skip
smoke mip 512^2|$data/smoke_houdini_half.vdb|--mode mip --res 512x512
smoke iso 0.5 512^2|$data/smoke_houdini_half.vdb|--mode iso --iso 0.5 --res 512x512
CT head dvr ct-bone 512^2|$work/head.vdb|--mode dvr --tf ct-bone --res 512x512
CT head iso 1500 512^2|$work/head.vdb|--mode iso --iso 1500 --res 512x512
CT head mip 512^2|$work/head.vdb|--mode mip --res 512x512
stent CT iso 500 1024^2|$work/ct.vdb|--mode iso --iso 500 $ctcam
stent CT dvr ct-skin-bone 1024^2|$work/ct.vdb|--mode dvr --tf ct-skin-bone $ctcam
LIST
echo "images in $work"
