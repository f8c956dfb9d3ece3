#!/usr/bin/env python3
"""Work-precision plot of benchmarks/work_precision's CSV: relative error
against the wall-clock time of the run, log-log, one curve per (case,
quantity), each point labelled with its dt factor (dt = factor x 1e-4).

    python3 benchmarks/plot_work_precision.py [runs/work_precision/work_precision.csv] [-o out.png]

Needs matplotlib (Debian: python3-matplotlib). Rows with status "ok" and an
error > 0 are drawn; the reference, the reference check and the twin rows are
not; a dashed horizontal line per quantity marks the relative spread of the
dt = 1e-4 run and its twins (status twin_spread), the chaotic floor of the
bed and the discharge, where there is one.
"""
import argparse
import csv
import math
import os
import sys
from collections import defaultdict


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("csv", nargs="?", default="runs/work_precision/work_precision.csv")
    p.add_argument("-o", "--out", default=None, help="PNG to write (default: beside the CSV)")
    p.add_argument("--quantities", default="", help="comma-separated case:quantity pairs to draw (default: all)")
    a = p.parse_args()
    if not os.path.exists(a.csv):
        sys.exit(f"plot_work_precision: no such file '{a.csv}' (run benchmarks/work_precision first)")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("plot_work_precision: matplotlib is not installed (Debian: apt-get install python3-matplotlib)")

    rows = read(a.csv)
    wanted = {q for q in a.quantities.split(",") if q}
    curves = defaultdict(list)
    twins = {}
    for r in rows:
        key = f"{r['case']}:{r['quantity']}"
        if wanted and key not in wanted:
            continue
        err, wall = number(r["rel_error"]), number(r["wall_s"])
        if r["status"] == "twin_spread" and err > 0:
            twins[key] = err
        if r["status"] != "ok" or not (err > 0) or not (wall > 0):
            continue
        curves[key].append((wall, err, number(r["factor"])))
    if not curves:
        sys.exit(f"plot_work_precision: no rows with status ok and an error > 0 in '{a.csv}'")

    fig, ax = plt.subplots(figsize=(9, 6.5))
    for key, pts in sorted(curves.items()):
        pts.sort()
        (line,) = ax.plot([w for w, _, _ in pts], [e for _, e, _ in pts], "o-", ms=4, label=key)
        for w, e, f in pts:
            ax.annotate(f"{f:g}", (w, e), textcoords="offset points", xytext=(3, 3), fontsize=6,
                        color=line.get_color())
        if key in twins:
            ax.axhline(twins[key], ls="--", lw=0.8, color=line.get_color())
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall-clock time of the run [s]")
    ax.set_ylabel("relative error against the reference")
    ax.set_title("grainflow work-precision (labels: dt / 1e-4; dashed: spread of the dt = 1e-4 twins)",
                 fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, ncol=2)
    out = a.out or os.path.join(os.path.dirname(a.csv) or ".", "work_precision.png")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
