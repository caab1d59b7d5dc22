#!/usr/bin/python3
"""Times scipy.ndimage on this machine against splinevdb's benchmarks, in one run.

Usage: /usr/bin/python3 tools/bench_vs_scipy.py BUILD_DIR [--quick]

Prints a Markdown table of the ratios behind the core's speed goals:
  prefilter of a dense 256^3 float volume: splinevdb prefilterVolume vs
      scipy.ndimage.spline_filter(order=3, mode='mirror', output=float32);
  value+gradient samples/s of bspline-interp + analytic through the sparse grid
      (random and ray-coherent points, one thread) vs scipy map_coordinates(order=3,
      prefilter=False) value only on the prefiltered 128^3 volume (one thread);
  the batch engine (tests/bench/bench_batch: BatchSampler::evaluate of 1M random and 1M
      ray-ordered points, one thread) against the same scipy figure, with its phases and the
      memory-bandwidth limit of the bytes it moves per point (a copy measured in its run).
One-thread figures are CPU times of the thread (time.thread_time for scipy, the thread's clock
in bench_batch): on a loaded machine they are the time each side was given; medians of
alternated runs.
"""
import json, os, subprocess, sys, time
import numpy as np
import scipy
import scipy.ndimage as ndi

build = sys.argv[1] if len(sys.argv) > 1 else "build"
quick = "--quick" in sys.argv
exe = os.path.join(build, "tests", "bench_reconstruction")
if not os.path.exists(exe):
    sys.exit(f"bench_vs_scipy: {exe} not found: build the project first (tools/build.sh)")

def best(f, reps):
    t = []
    for _ in range(reps):
        t0 = time.perf_counter(); f(); t.append(time.perf_counter() - t0)
    return min(t)

rng = np.random.default_rng(2)
vol = rng.random((256, 256, 256), dtype=np.float32)
t_scipy_pref = best(lambda: ndi.spline_filter(vol, order=3, mode='mirror', output=np.float32), 1 if quick else 3)

n = 128
k, j, i = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing='ij')
small = (np.sin(0.11 * i) * np.cos(0.07 * j) * np.sin(0.05 * k + 0.3)).astype(np.float32)
coef = ndi.spline_filter(small, order=3, mode='mirror', output=np.float64)
m = 200_000 if quick else 1_000_000
pts = rng.uniform(2.0, n - 3.0, size=(3, m))
def cpu(f):
    t0 = time.thread_time(); f(); return time.thread_time() - t0
scipy_map = lambda: ndi.map_coordinates(coef, pts, order=3, prefilter=False, mode='mirror')
t_scipy_map = best(scipy_map, 1 if quick else 3)

# The batch engine and scipy's CPU time per point, alternated.
batch_exe = os.path.join(build, "tests", "bench_batch")
cpu_scipy, batch_runs = [], []
for _ in range(1 if quick else 3):
    cpu_scipy.append(cpu(scipy_map) / m * 1e9)
    out = subprocess.run([batch_exe, "--points", str(m), "--runs", "1" if quick else "3"],
                         check=True, capture_output=True, text=True).stdout
    batch_runs.append({k: float(v) for k, v in (line.split() for line in out.splitlines())})
cpu_scipy.append(cpu(scipy_map) / m * 1e9)
med = lambda v: sorted(v)[len(v) // 2]
ns_scipy_cpu = med(cpu_scipy)
batch = {k: med([r[k] for r in batch_runs]) for k in batch_runs[0]}

flt = "BM_PrefilterVolume256|BM_Sample/filter:5/gradient:2/"
out = subprocess.run([exe, f"--benchmark_filter={flt}", "--benchmark_format=json",
                      "--benchmark_min_time=" + ("0.1" if quick else "0.5")],
                     check=True, capture_output=True, text=True).stdout
res = {b["name"]: b for b in json.loads(out)["benchmarks"]}
def sec(name):  # real time in seconds per iteration
    b = res[name]; unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
    return b["real_time"] * unit
t_pref1 = sec("BM_PrefilterVolume256/threads:1/real_time")
t_prefN = sec("BM_PrefilterVolume256/threads:0/real_time")
ns_scipy = t_scipy_map / m * 1e9
ns_rand = sec("BM_Sample/filter:5/gradient:2/coherent:0") * 1e9
ns_coh = sec("BM_Sample/filter:5/gradient:2/coherent:1") * 1e9
print(f"scipy {scipy.__version__}, numpy {np.__version__}, {os.cpu_count()} cores\n")
print("| measurement | scipy | splinevdb | ratio | goal |")
print("|---|---|---|---|---|")
print(f"| prefilter 256^3 float, 1 thread | {t_scipy_pref*1e3:.0f} ms | {t_pref1*1e3:.0f} ms | {t_scipy_pref/t_pref1:.1f}x | |")
print(f"| prefilter 256^3 float, all threads | {t_scipy_pref*1e3:.0f} ms | {t_prefN*1e3:.0f} ms | {t_scipy_pref/t_prefN:.1f}x | >= 10x |")
print(f"| bspline-interp value+gradient, random points, per core | {ns_scipy:.0f} ns (value only) | {ns_rand:.0f} ns | {ns_scipy/ns_rand:.1f}x | >= 20x |")
print(f"| bspline-interp value+gradient, ray-coherent, per core | {ns_scipy:.0f} ns (value only) | {ns_coh:.0f} ns | {ns_scipy/ns_coh:.1f}x | >= 20x |")

print(f"\nBatch engine, one thread (CPU time), {m} points; scipy value only: {ns_scipy_cpu:.0f} ns/point (CPU)\n")
print("| points | BatchSampler value+gradient | ratio to scipy | goal | check / bin / evaluate | Sampler point by point | x bandwidth limit |")
print("|---|---|---|---|---|---|---|")
for name, goal in (("random", 10), ("rays", 20)):
    ns = batch[f"{name}_batch_ns"]
    r = ns_scipy_cpu / ns
    print(f"| {name} | {ns:.1f} ns | {r:.1f}x | >= {goal}x ({'met' if r >= goal else 'missed'}) | "
          f"{batch[name + '_check_ns']:.1f} / {batch[name + '_bin_ns']:.1f} / {batch[name + '_evaluate_ns']:.1f} ns | "
          f"{batch[name + '_sampler_ns']:.1f} ns ({ns_scipy_cpu / batch[name + '_sampler_ns']:.1f}x) | "
          f"{ns / batch['bandwidth_limit_ns']:.1f}x |")
print(f"\ncopy bandwidth {batch['copy_bandwidth_GBps']:.1f} GB/s (read + write, one thread); the batch engine moves "
      f"{batch['bytes_per_point']:.0f} bytes per point: {batch['bandwidth_limit_ns']:.1f} ns per point at that bandwidth")
