#!/usr/bin/python3
"""Plots the output of tools/measure_mpi_scaling.sh: wall time and the largest rank's peak RSS
against the number of ranks, one line per CSV (e.g. one per render mode), with the single process
(ranks 0 in the CSV) as a dashed line of the same colour.

Usage: /usr/bin/python3 tools/plot_mpi_scaling.py OUT.png LABEL=scaling.csv [LABEL=scaling.csv ...]
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    rows = list(csv.DictReader(open(path)))
    single = [r for r in rows if int(r["ranks"]) == 0]
    parts = [r for r in rows if int(r["ranks"]) > 0]
    if not single or not parts:
        sys.exit(f"{path}: expected a line with ranks 0 (the single process) and lines with ranks >= 1")
    return single[0], parts


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out = sys.argv[1]
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(10, 4))
    for k, arg in enumerate(sys.argv[2:]):
        label, _, path = arg.partition("=")
        single, parts = read(path)
        colour = f"C{k}"
        n = [int(r["ranks"]) for r in parts]
        ax_t.plot(n, [float(r["wall_s"]) for r in parts], "o-", color=colour, label=f"{label}: splinevdb-mpi")
        ax_t.axhline(float(single["wall_s"]), color=colour, ls="--", label=f"{label}: splinevdb (one process)")
        ax_m.plot(n, [float(r["max_rank_rss_mib"]) for r in parts], "o-", color=colour, label=f"{label}: largest rank")
        ax_m.axhline(float(single["max_rank_rss_mib"]), color=colour, ls="--", label=f"{label}: one process")
    ax_t.set_xlabel("ranks (oversubscribed on the cores measured)")
    ax_t.set_ylabel("wall time of the run [s]")
    ax_m.set_xlabel("ranks")
    ax_m.set_ylabel("peak RSS of the largest rank [MiB]")
    for ax in (ax_t, ax_m):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax.set_xticks(sorted({int(r["ranks"]) for r in parts}))
    ax_m.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
