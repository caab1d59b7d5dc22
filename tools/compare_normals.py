#!/usr/bin/python3
"""Normal quality on a coarse level set: splinevdb render (normals AOV) vs vdb_render -shader normal.

Writes `vdb_tool -sphere d=24 r=1 w=3` (a 3-voxel narrow band), renders it with an orthographic
camera looking down -Z with both renderers, and prints the mean / 95th-percentile / max angular
error atan2(|n x n_hat|, n . n_hat) of the normals against the analytic unit sphere, over the
pixels both hit whose ray passes within 0.95 of the sphere's radius (the grazing rim excluded).
splinevdb is measured as stored (--band 0) and with the band rebuilt wider (--band 4, 6, 8).

Usage: /usr/bin/python3 tools/compare_normals.py [SPLINEVDB_BINARY] [WORKDIR]
Needs vdb_tool, vdb_render and python3-openimageio.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import OpenImageIO as oiio

RES = 512
FRAME = 2.4


def read(path, channels):
    buf = oiio.ImageBuf(path)
    spec = buf.spec()
    names = list(spec.channelnames)
    px = buf.get_pixels(oiio.FLOAT).reshape(spec.height, spec.width, spec.nchannels)
    return np.stack([px[:, :, names.index(c)] for c in channels], axis=-1)


def analytic():
    c = (np.arange(RES) + 0.5) / RES
    X, Y = np.meshgrid((c - 0.5) * FRAME, (0.5 - c) * FRAME)
    r2 = X * X + Y * Y
    n = np.stack([X, Y, np.sqrt(np.maximum(0.0, 1.0 - r2))], axis=-1)
    return n, r2 < 0.95 ** 2


def angles(n, n_hat, mask):
    cross = np.linalg.norm(np.cross(n, n_hat), axis=-1)
    dot = np.sum(n * n_hat, axis=-1)
    a = np.degrees(np.arctan2(cross, dot))[mask]
    return a.mean(), np.percentile(a, 95), a.max(), a.size


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.environ.get("SPLINEVDB_BUILD_DIR", os.path.join(here, "..", "build")), "splinevdb")
    work = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp()
    os.makedirs(work, exist_ok=True)
    vdb = os.path.join(work, "sphere24.vdb")
    subprocess.run(["vdb_tool", "-quiet", "-sphere", "d=24", "r=1", "w=3", "-write", vdb], check=True)
    n_hat, inner = analytic()

    vr = os.path.join(work, "vdb_render_normal.exr")
    subprocess.run(["vdb_render", vdb, vr, "-camera", "ortho", "-frame", str(FRAME), "-translate", "0,0,3",
                    "-lookat", "0,0,0", "-up", "0,1,0", "-res", f"{RES}x{RES}", "-shader", "normal"], check=True)
    n_vr = 2.0 * read(vr, ["R", "G", "B"]) - 1.0  # NormalShader writes (n + 1) / 2
    hit_vr = np.abs(np.linalg.norm(n_vr, axis=-1) - 1.0) < 0.05

    rows = []
    m, p95, mx, cnt = angles(n_vr, n_hat, inner & hit_vr)
    rows.append(("vdb_render -shader normal", m, p95, mx, cnt))
    results = {}
    for gradient in ["central", "analytic"]:
        for band in ([0, 4, 6, 8] if gradient == "analytic" else [0]):
            out = os.path.join(work, f"splinevdb_{gradient}_band{band}.exr")
            subprocess.run([binary, "render", vdb, out, "--camera", "ortho", "--frame", str(FRAME), "--eye", "0,0,3",
                            "--lookat", "0,0,0", "--up", "0,1,0", "--res", f"{RES}x{RES}", "--aov", "normal",
                            "--gradient", gradient, "--band", str(band), "-q"], check=True)
            n = read(out, ["N.X", "N.Y", "N.Z"])
            hit = np.linalg.norm(n, axis=-1) > 0.5
            m, p95, mx, cnt = angles(n, n_hat, inner & hit & hit_vr)
            label = f"splinevdb bspline-interp + {gradient}, band {band if band else 'as stored (3)'}"
            rows.append((label, m, p95, mx, cnt))
            results[(gradient, band)] = m
    print(f"normal angular error vs the analytic sphere, {RES}x{RES} ortho, pixels within 0.95 r (degrees)")
    print(f"{'renderer':58s} {'mean':>8s} {'p95':>8s} {'max':>8s} {'pixels':>7s}")
    for label, m, p95, mx, cnt in rows:
        print(f"{label:58s} {m:8.4f} {p95:8.4f} {mx:8.4f} {cnt:7d}")
    base = rows[0][1]
    best = min(results.values())
    print(f"ratio vdb_render mean / best splinevdb mean: {base / best:.1f}x (goal >= 10x)")
    print(f"images in {work}")


if __name__ == "__main__":
    main()
