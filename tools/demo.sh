#!/usr/bin/env bash
# README command 1: installs the packages, builds splinevdb, then runs the main job on
# an embedded default dataset and writes what it made to out/demo/.
#
# Dataset: the CT of a stented aorta shipped by Debian's python3-imageio
# (imageio/resources/images/stent.npz, int16 256x128x128, BSD-2-Clause); when that
# package is missing, a Marschner-Lobb volume (REFERENCE.md §7) generated here.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bash "$root/tools/build.sh"
build=${SPLINEVDB_BUILD_DIR:-$root/build}
svdb="$build/splinevdb"
out="$root/out/demo"
mkdir -p "$out"
py=/usr/bin/python3

# ---- the default dataset, as a .npy file (C order, shape (nz, ny, nx), x fastest)
"$py" - "$out" <<'PY'
import os, sys, numpy as np
out = sys.argv[1]
try:
    import imageio
    p = os.path.join(os.path.dirname(imageio.__file__), "resources", "images", "stent.npz")
    vol = np.load(p)["arr_0"]          # (256, 128, 128) int16: z, y, x
    name = "stent CT (python3-imageio)"
except Exception:
    n = 41                               # Marschner-Lobb on [-1,1]^3, 41^3 nodes
    c = -1 + 0.05 * np.arange(n)
    z, y, x = np.meshgrid(c, c, c, indexing="ij")
    r = np.sqrt(x * x + y * y); a, fm = 0.25, 6.0
    vol = ((1 - np.sin(np.pi * z / 2) + a * (1 + np.cos(2 * np.pi * fm * np.cos(np.pi * r / 2)))) / (2 * (1 + a))).astype(np.float32)
    name = "Marschner-Lobb 41^3 (generated)"
np.save(os.path.join(out, "input.npy"), vol)
open(os.path.join(out, "input.txt"), "w").write(name + "\n")
print(f"demo dataset: {name}, array shape {vol.shape} (z, y, x), dtype {vol.dtype}")
PY

# ---- convert: sparse grid (air below -> background) plus its B-spline coefficients
"$svdb" convert "$out/input.npy" "$out/volume.vdb" --name density --tolerance 1e-3 --coefficients --quiet
"$svdb" info "$out/volume.vdb" | tee "$out/info.txt"

# ---- probe a few points with every gradient estimator of the interpolating spline
printf '64 64 128\n64.5 60.25 100.75\n30.5 90.5 200.5\n' > "$out/points.txt"
for g in central improved-central analytic; do
  echo "bspline-interp + $g: x y z value gx gy gz"
  "$svdb" sample "$out/volume.vdb" --filter bspline-interp --gradient "$g" --points "$out/points.txt"
done | tee "$out/samples.txt"

# ---- pictures
if "$svdb" render --help >/dev/null 2>&1; then
  "$svdb" render "$out/volume.vdb" "$out/iso.png" --mode iso --iso 600 --res 512x512 --quiet
  "$svdb" render "$out/volume.vdb" "$out/dvr.png" --mode dvr --tf ct-bone --res 512x512 --quiet
  for g in central improved-central analytic; do
    "$svdb" render "$out/volume.vdb" "$out/iso_$g.png" --mode iso --iso 600 --gradient "$g" --res 400x400 --quiet
  done
  if command -v oiiotool >/dev/null; then
    oiiotool "$out/iso_central.png" "$out/iso_improved-central.png" "$out/iso_analytic.png" --mosaic 3x1 -o "$out/gradients_side_by_side.png"
  fi
  echo "demo: pictures in $out: iso.png dvr.png gradients_side_by_side.png (central | improved-central | analytic)"
else
  echo "demo: this build has no render subcommand; see $out for the converted volume and samples"
fi
