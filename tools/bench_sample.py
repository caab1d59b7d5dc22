#!/usr/bin/python3
"""Times `splinevdb sample` on 1M points read from a file, phase by phase, in one invocation.

Usage: PYTHONPATH=BUILD/python /usr/bin/python3 tools/bench_sample.py BUILD_DIR [--quick]
           [--points N] [--baseline OTHER_SPLINEVDB]

A 128^3 smooth volume with its coefficients stored (so no build is timed), N random index
points (default 1M) in a text file written with "%.17g". Runs `sample --stats` (bspline-interp,
analytic gradient) RUNS times and prints the median wall time of each phase it reports (read
grid, parse, sample, print) and their shares; with --baseline, another splinevdb binary (e.g.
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

phase_re = re.compile(r"read grid \+ coefficients ([0-9.]+) s, parse ([0-9.]+) s, sample ([0-9.]+) s, print ([0-9.]+) s")


def run(binary, stats):
    args = [binary, "sample", vdb, "--points", pts_file] + (["--stats"] if stats else [])
    with open(out_file, "wb") as out:
        t0 = time.perf_counter()
        p = subprocess.run(args, stdout=out, stderr=subprocess.PIPE, text=True, check=True)
        wall = time.perf_counter() - t0
    return wall, phase_re.search(p.stderr) if stats else None


walls, base_walls, phases = [], [], []
for _ in range(runs):
    wall, match = run(exe, True)
    walls.append(wall)
    phases.append([float(x) for x in match.groups()])
    if baseline:
        base_walls.append(run(baseline, False)[0])
lines = sum(1 for _ in open(out_file))
assert lines == m, (lines, m)

med = [statistics.median(p[c] for p in phases) for c in range(4)]
names = ["read grid + coefficients", "parse", "sample", "print"]
print(f"splinevdb sample, {m} points from a {os.path.getsize(pts_file) / 1e6:.0f} MB file, {os.cpu_count()} cores, "
      f"median of {runs} runs\n")
print("| phase | wall time | ns/point | share of the phases |")
print("|---|---|---|---|")
for name, t in zip(names, med):
    print(f"| {name} | {t * 1e3:.0f} ms | {t / m * 1e9:.0f} | {100 * t / sum(med):.0f}% |")
print(f"| whole process | {statistics.median(walls) * 1e3:.0f} ms | {statistics.median(walls) / m * 1e9:.0f} | |")
print(f"\nparse / sample {med[1] / med[2]:.2f}, print / sample {med[3] / med[2]:.2f}")
if baseline:
    print(f"baseline {baseline}: {statistics.median(base_walls) * 1e3:.0f} ms whole process, "
          f"{statistics.median(base_walls) / statistics.median(walls):.2f}x this one's time")
