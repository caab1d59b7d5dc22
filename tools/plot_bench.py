#!/usr/bin/python3
"""Plots of `splinevdb bench` from its CSV files (run with Debian's /usr/bin/python3 + python3-matplotlib).

usage: plot_bench.py DIR    reads DIR/{accuracy,speed,convergence,tolerance}.csv, writes
  DIR/pareto.png       error vs ns/sample per method on Marschner-Lobb 41^3, Pareto front marked
  DIR/convergence.png  error vs h (log-log) with the fitted orders beside the theoretical ones
  DIR/tolerance.png    coefficient tolerance vs memory, active voxels and reconstruction error
  DIR/fig5_labelled.png the paper's Fig. 5 panels (DIR/fig5_gradients.png, rendered by the bench) with titles
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FIELD = "marschner-lobb-41"
COLORS = {"nearest": "tab:gray", "trilinear": "tab:blue", "catmull-rom": "tab:orange",
          "mitchell": "tab:purple", "bspline-approx": "tab:green", "bspline-interp": "tab:red"}
MARKERS = {"central": "o", "improved-central": "s", "analytic": "^", "none": "D"}


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def pareto(points):
    """Indices of the points not dominated in (cost, error), both minimised, sorted by cost."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def scatter_with_front(ax, rows, xkey, ykey, label_of, title, xlabel, ylabel):
    pts = [(float(r[xkey]), float(r[ykey])) for r in rows]
    front = pareto(pts)
    for i, r in enumerate(rows):
        ax.scatter(pts[i][0], pts[i][1], color=COLORS.get(r["filter"], "k"),
                   marker=MARKERS.get(r.get("gradient", "none"), "o"), s=70 if i in front else 35,
                   edgecolors="k" if i in front else "none", zorder=3)
        if i in front or len(rows) <= 8:  # colour = filter, marker = gradient identify the others
            ax.annotate(label_of(r), pts[i], textcoords="offset points", xytext=(5, 4), fontsize=7.5,
                        fontweight="bold" if i in front else "normal")
    fx = [pts[i][0] for i in front]
    fy = [pts[i][1] for i in front]
    ax.step(fx, fy, where="post", color="k", lw=1.2, ls="--", label="Pareto front (outlined, labelled)", zorder=2)
    ax.set_yscale("log")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")


def plot_pareto(d):
    acc = [r for r in read(os.path.join(d, "accuracy.csv")) if r["field"] == FIELD]
    speed = {(r["filter"], r["gradient"]): r for r in read(os.path.join(d, "speed.csv")) if r["grid"] == FIELD}
    rows = []
    for a in acc:
        s = speed.get((a["filter"], a["gradient"]))
        if s:
            rows.append({**a, **s})
    # Value: one point per filter (the value does not depend on the gradient estimator).
    seen, vrows = set(), []
    for r in rows:
        if r["filter"] not in seen:
            seen.add(r["filter"])
            vrows.append({**r, "gradient": "none"})
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    scatter_with_front(axes[0], vrows, "ns_value_random", "value_rms", lambda r: r["filter"],
                       "Value: RMS error vs cost (Marschner-Lobb 41^3)", "ns per value (random points, 1 thread)",
                       "value RMS error")
    scatter_with_front(axes[1], rows, "ns_sample_random", "angle_mean_deg",
                       lambda r: r["filter"] + "/" + r["gradient"],
                       "Normal: mean angular error vs cost (on the exact 0.5 isosurface)",
                       "ns per value + gradient (random points, 1 thread)", "mean normal error (degrees)")
    handles = [plt.Line2D([], [], color=c, marker="o", ls="", label=f) for f, c in COLORS.items()]
    handles += [plt.Line2D([], [], color="k", marker=m, ls="", label=g) for g, m in MARKERS.items() if g != "none"]
    fig.legend(handles=handles, loc="lower center", ncol=9, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(os.path.join(d, "pareto.png"), dpi=110)
    plt.close(fig)


def plot_convergence(d):
    rows = read(os.path.join(d, "convergence.csv"))
    series = {}
    for r in rows:
        series.setdefault((r["filter"], r["gradient"], r["quantity"], r["field"]), []).append(r)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    for (f, g, q, field), rs in series.items():
        ax = axes[0] if q == "value" else axes[1]
        h = [float(r["h"]) for r in rs]
        e = [float(r["error"]) for r in rs]
        th = float(rs[0]["theory"])
        name = f if q == "value" else f + "/" + g
        if field == "sine-1d":
            name += " (1D)"
        lab = "%s: %.2f" % (name, float(rs[0]["fitted_order"])) + (" (theory %.0f)" % th if th > 0 else "")
        ax.loglog(h, e, marker=MARKERS.get(g, "D"), color=COLORS.get(f, "k"),
                  ls=":" if field == "sine-1d" else "-", label=lab)
    for ax, q in zip(axes, ["value", "gradient"]):
        ax.set_title("%s RMS error vs h, fitted order (sine product, 24-voxel margin)" % q, fontsize=10)
        ax.set_xlabel("h (1 / samples per wavelength)")
        ax.set_ylabel("RMS %s error" % q)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "convergence.png"), dpi=110)
    plt.close(fig)


def plot_tolerance(d):
    rows = read(os.path.join(d, "tolerance.csv"))
    tol = [float(r["tolerance"]) for r in rows]
    mb = [float(r["bytes"]) / 2 ** 20 for r in rows]
    vox = [float(r["active_voxels"]) / 1e3 for r in rows]
    err = [max(float(r["max_error_rel"]), 1e-12) for r in rows]
    ms = [1e3 * float(r["build_seconds"]) for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.6))
    ax[0].semilogx(tol, mb, "o-", color="tab:blue", label="memory (MB)")
    ax[0].set_ylabel("coefficient grid memUsage (MB)", color="tab:blue")
    twin = ax[0].twinx()
    twin.semilogx(tol, vox, "s-", color="tab:green", label="active voxels")
    twin.set_ylabel("active coefficient voxels (thousands)", color="tab:green")
    ax[0].invert_xaxis()
    ax[0].set_xlabel("coefficient tolerance (relative)")
    ax[0].set_title("Sparse coefficients: memory and voxels (ML 41^3 block)", fontsize=10)
    ax[0].grid(True, which="both", alpha=0.3)
    ax[2].semilogx(tol, ms, "^-", color="tab:orange")
    ax[2].invert_xaxis()
    ax[2].set_xlabel("coefficient tolerance (relative)")
    ax[2].set_ylabel("build time (ms, all threads)")
    ax[2].set_title("Coefficient build time", fontsize=10)
    ax[2].grid(True, which="both", alpha=0.3)
    ax[1].loglog(tol, err, "o-", color="tab:red", label="max |value - value(1e-9)| / range")
    ax[1].loglog(tol, tol, "k--", lw=0.8, label="error = tolerance")
    ax[1].axhline(1.19e-7, color="gray", ls=":", label="float epsilon")
    ax[1].invert_xaxis()
    ax[1].set_xlabel("coefficient tolerance (relative)")
    ax[1].set_ylabel("max reconstruction error")
    ax[1].set_title("Reconstruction error caused by the tolerance", fontsize=10)
    ax[1].grid(True, which="both", alpha=0.3)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "tolerance.png"), dpi=110)
    plt.close(fig)


def plot_fig5(d):
    src = os.path.join(d, "fig5_gradients.png")
    if not os.path.exists(src):
        return False
    img = plt.imread(src)
    h, w = img.shape[:2]
    n = 5
    titles = ["central differences", "improved central (paper §5)", "analytic B-spline (eq. 4.11)",
              "4 x |central - analytic|", "4 x |improved - analytic|"]
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.6))
    for k, ax in enumerate(axes):
        ax.imshow(img[:, k * w // n:(k + 1) * w // n])
        ax.set_title(titles[k], fontsize=9)
        ax.axis("off")
    fig.suptitle("Stent CT iso surface, bspline-interp, three gradient estimators (same camera)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "fig5_labelled.png"), dpi=110)
    plt.close(fig)
    return True


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    plot_pareto(d)
    plot_convergence(d)
    plot_tolerance(d)
    names = ["pareto.png", "convergence.png", "tolerance.png"] + (["fig5_labelled.png"] if plot_fig5(d) else [])
    print("plots: " + ", ".join(os.path.join(d, n) for n in names))


if __name__ == "__main__":
    main()
