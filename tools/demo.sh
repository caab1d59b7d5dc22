#!/usr/bin/env bash
# README command 1: installs the packages, builds splinevdb, then runs the main job on
# an embedded default dataset and writes what it made to out/demo/.
#
# Dataset: the CT of a stented aorta shipped by Debian's python3-imageio
# (imageio/resources/images/stent.npz, int16 256x128x128, BSD-2-Clause); when that
# package is missing, a Marschner-Lobb volume (docs/bspline.md §5) generated here.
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

# ---- pictures (render section)
# Stent CT: air 0, soft tissue ~100-300, contrast-filled graft lumen and bone ~400-1000, metal 2000.
# Iso 500 is the stent graft's wall and wires; seen from the front (-y) with z up; the camera
# frames the blocks the mode can see. The generated fallback volume uses the default camera.
if "$svdb" render --help >/dev/null 2>&1; then
  if grep -q stent "$out/input.txt"; then
    iso=500
    view=(--eye 64,-330,128 --up 0,0,1)
    zoom=(--eye 64,-330,128 --lookat 60,64,175 --fov 14 --up 0,0,1)   # the upper stent, for the gradient comparison
    res=480x800
  else
    iso=0.5; view=(); zoom=(); res=640x640
  fi
  common=(--coeff-tolerance 1e-3 --quiet)   # reuses the coefficients stored by convert
  "$svdb" render "$out/volume.vdb" "$out/iso.png" --mode iso --iso "$iso" --res "$res" "${view[@]}" "${common[@]}"
  "$svdb" render "$out/volume.vdb" "$out/dvr.png" --mode dvr --tf ct-skin-bone --res "$res" "${view[@]}" "${common[@]}"
  for g in central improved-central analytic; do
    "$svdb" render "$out/volume.vdb" "$out/iso_$g.png" --mode iso --iso "$iso" --gradient "$g" --res 480x480 \
      "${zoom[@]}" "${common[@]}"
  done
  # central | improved-central | analytic | |analytic - central| (x3, black = equal)
  "$py" - "$out" <<'PY'
import os, sys, numpy as np, imageio
out = sys.argv[1]
ims = [imageio.imread(os.path.join(out, f"iso_{g}.png"))[:, :, :3].astype(float)
       for g in ("central", "improved-central", "analytic")]
d = np.abs(ims[2] - ims[0]).mean(axis=-1)
s = np.clip(3.0 * d, 0, 255)
diff = np.stack([np.clip(2.0 * s, 0, 255), np.clip(1.2 * s, 0, 255), 0.3 * s], axis=-1)
imageio.imwrite(os.path.join(out, "difference_analytic_central.png"), diff.astype(np.uint8))
gap = np.full((ims[0].shape[0], 8, 3), 40.0)
row = np.concatenate([ims[0], gap, ims[1], gap, ims[2], gap, diff], axis=1)
imageio.imwrite(os.path.join(out, "gradients_side_by_side.png"), row.astype(np.uint8))
print(f"demo: |analytic - central| shading difference: mean {d.mean():.2f}, 99th percentile {np.percentile(d, 99):.0f} (8-bit levels)")
PY
  echo "demo: pictures in $out: iso.png dvr.png gradients_side_by_side.png (central | improved-central | analytic | difference x3)"
else
  echo "demo: this build has no render subcommand; see $out for the converted volume and samples"
fi
