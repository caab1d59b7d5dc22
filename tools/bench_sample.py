#!/usr/bin/python3
"""Times `splinevdb sample` on 1M points read from a file, phase by phase, in one invocation.

Usage: PYTHONPATH=BUILD/python /usr/bin/python3 tools/bench_sample.py BUILD_DIR [--quick]
           [--points N] [--baseline OTHER_SPLINEVDB]

A 128^3 smooth volume with its coefficients stored (so no build is timed), N random index
points (default 1M) in a text file written with "%.17g" and in a float64 .npy. Runs
`sample --stats` (bspline-interp, analytic gradient) RUNS times on each, alternately, and prints
the median wall time of each phase it reports (read grid, parse, sample, print) and their shares; with --baseline, another splinevdb binary (e.g.
the main branch's) runs alternately on the same files and the whole-process ratio is printed.
Output goes to a file (as `> out.txt` would), never to a terminal.
"""
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import splinevdb

build = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else "build"
quick = "--quick" in sys.argv
m = 200_000 if quick else 1_000_000
if "--points" in sys.argv:
    m = int(sys.argv[sys.argv.index("--points") + 1])
baseline = sys.argv[sys.argv.index("--baseline") + 1] if "--baseline" in sys.argv else None
runs = 3 if quick else 5
exe = os.path.join(build, "splinevdb")

work = tempfile.mkdtemp(prefix="bench_sample_")
n = 128
k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
vol = (np.sin(0.11 * i) * np.cos(0.07 * j) * np.sin(0.05 * k + 0.3)).astype(np.float32)
grid = splinevdb.from_numpy(vol)
vdb = os.path.join(work, "vol.vdb")
splinevdb.write(vdb, [grid, grid.coefficients()])
pts = np.random.default_rng(5).uniform(0.0, n - 1.0, size=(m, 3))
pts_file = os.path.join(work, "pts.txt")
np.savetxt(pts_file, pts, fmt="%.17g")
out_file = os.path.join(work, "out.txt")
pts_npy, out_npy = os.path.join(work, "pts.npy"), os.path.join(work, "out.npy")
np.save(pts_npy, pts)

phase_re = re.compile(r"read grid \+ coefficients ([0-9.]+) s, parse ([0-9.]+) s, sample ([0-9.]+) s, print ([0-9.]+) s")


def run(binary, stats, npy=False):
    if npy:
        args = [binary, "sample", vdb, "--points", pts_npy, "--output", out_npy, "--stats"]
        t0 = time.perf_counter()
        p = subprocess.run(args, stderr=subprocess.PIPE, text=True, check=True)
        return time.perf_counter() - t0, phase_re.search(p.stderr)
    args = [binary, "sample", vdb, "--points", pts_file] + (["--stats"] if stats else [])
    with open(out_file, "wb") as out:
        t0 = time.perf_counter()
        p = subprocess.run(args, stdout=out, stderr=subprocess.PIPE, text=True, check=True)
        wall = time.perf_counter() - t0
    return wall, phase_re.search(p.stderr) if stats else None


walls, base_walls, phases, npy_walls, npy_phases = [], [], [], [], []
for _ in range(runs):
    wall, match = run(exe, True)
    walls.append(wall)
    phases.append([float(x) for x in match.groups()])
    wall, match = run(exe, True, npy=True)
    npy_walls.append(wall)
    npy_phases.append([float(x) for x in match.groups()])
    if baseline:
        base_walls.append(run(baseline, False)[0])
lines = sum(1 for _ in open(out_file))
assert lines == m, (lines, m)

assert np.load(out_npy).shape == (m, 4)

med = [statistics.median(p[c] for p in phases) for c in range(4)]
npy_med = [statistics.median(p[c] for p in npy_phases) for c in range(4)]
print(f"splinevdb sample, {m} points from a {os.path.getsize(pts_file) / 1e6:.0f} MB text file (to text on "
      f"standard output) and from a {os.path.getsize(pts_npy) / 1e6:.0f} MB .npy (to an (N, 4) .npy), "
      f"{os.cpu_count()} cores, median of {runs} alternated runs\n")
print("| phase | text: wall time | ns/point | share | .npy: wall time | ns/point | share |")
print("|---|---|---|---|---|---|---|")
names = ["read grid + coefficients", "parse (.npy: read)", "sample", "print (.npy: write)"]
for name, t, u in zip(names, med, npy_med):
    print(f"| {name} | {t * 1e3:.0f} ms | {t / m * 1e9:.0f} | {100 * t / sum(med):.0f}% "
          f"| {u * 1e3:.0f} ms | {u / m * 1e9:.0f} | {100 * u / sum(npy_med):.0f}% |")
tw, nw = statistics.median(walls), statistics.median(npy_walls)
print(f"| whole process | {tw * 1e3:.0f} ms | {tw / m * 1e9:.0f} | | {nw * 1e3:.0f} ms | {nw / m * 1e9:.0f} | |")
print(f"\ntext: parse / sample {med[1] / med[2]:.2f}, print / sample {med[3] / med[2]:.2f}")
print(f".npy: read / sample {npy_med[1] / npy_med[2]:.2f}, write / sample {npy_med[3] / npy_med[2]:.2f}; "
      f"whole process {tw / nw:.2f}x faster than text")
if baseline:
    print(f"baseline {baseline}: {statistics.median(base_walls) * 1e3:.0f} ms whole process, "
          f"{statistics.median(base_walls) / statistics.median(walls):.2f}x this one's time")
