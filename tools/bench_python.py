#!/usr/bin/python3
"""Times the Python module's Sampler against scipy.ndimage.map_coordinates, in one run.

Usage: PYTHONPATH=BUILD/python /usr/bin/python3 tools/bench_python.py [--quick] [--points N]

1M random points (world space) in a 128^3 volume. splinevdb: Sampler.sample (bspline-interp,
analytic gradient: value and gradient), the whole Python call (point conversion, sampling on all
cores, result arrays), with the coefficients built beforehand. scipy: map_coordinates(order=3,
prefilter=False), value only, on the same volume prefiltered to float64 (spline_filter of the
volume padded with 16 voxels of zeros: the VDB zero-background convention). Each side is timed alternately, best of
REPS, and the ratio of the best times is printed; also the index-space call and values() alone.
"""
import os
import sys
import time

import numpy as np
import scipy
import scipy.ndimage as ndi

import splinevdb

quick = "--quick" in sys.argv
m = 200_000 if quick else 1_000_000
if "--points" in sys.argv:
    m = int(sys.argv[sys.argv.index("--points") + 1])
reps = 3 if quick else 7

n = 128
k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
vol = (np.sin(0.11 * i) * np.cos(0.07 * j) * np.sin(0.05 * k + 0.3)).astype(np.float32)  # [z, y, x]
# The zero background of the VDB field: the volume embedded in PAD voxels of zeros (beyond the
# coefficients' halo), prefiltered by scipy.
PAD = 16
coef = ndi.spline_filter(np.pad(vol.astype(np.float64), PAD), order=3, mode="grid-constant", output=np.float64)

spacing, origin = (0.8, 1.0, 1.25), (-10.0, 5.0, 2.0)
grid = splinevdb.from_numpy(vol, spacing=spacing, origin=origin)
sampler = splinevdb.Sampler(grid, filter="bspline-interp", gradient="analytic")  # builds the coefficients

rng = np.random.default_rng(2)
ijk = rng.uniform(0.0, n - 1.0, size=(m, 3))  # x, y, z index coordinates
world = ijk * np.array(spacing) + np.array(origin)
zyx = np.ascontiguousarray(ijk[:, ::-1].T) + PAD  # scipy's rows: z, y, x

# The two agree (value) before anything is timed.
check = slice(0, 20000)
ref = ndi.map_coordinates(coef, zyx[:, check], order=3, prefilter=False, mode="grid-constant")
err = np.abs(sampler.values(world[check]) - ref).max()
assert err < 1e-5, err

runs = {
    "scipy": lambda: ndi.map_coordinates(coef, zyx, order=3, prefilter=False, mode="grid-constant"),
    "sample world": lambda: sampler.sample(world),
    "sample index": lambda: sampler.sample(ijk, space="index"),
    "values world": lambda: sampler.values(world),
}
best = {name: float("inf") for name in runs}
for _ in range(reps):
    for name, f in runs.items():
        t0 = time.perf_counter()
        f()
        best[name] = min(best[name], time.perf_counter() - t0)

print(f"scipy {scipy.__version__}, numpy {np.__version__}, {os.cpu_count()} cores, {m} points, "
      f"128^3 volume, best of {reps}, max |value - scipy| {err:.1e}\n")
print("| call | time | ns/point | speed-up over scipy (value only) |")
print("|---|---|---|---|")
for name, t in best.items():
    what = {"scipy": "map_coordinates(order=3, prefilter=False) value",
            "sample world": "Sampler.sample(world) value + gradient",
            "sample index": "Sampler.sample(index) value + gradient",
            "values world": "Sampler.values(world) value"}[name]
    ratio = "1.0x" if name == "scipy" else f"{best['scipy'] / t:.1f}x"
    print(f"| {what} | {t * 1e3:.1f} ms | {t / m * 1e9:.0f} | {ratio} |")
print(f"\ngoal: value + gradient in world space >= 10x scipy's value: "
      f"{best['scipy'] / best['sample world']:.1f}x ({'met' if best['scipy'] / best['sample world'] >= 10 else 'missed'})")
