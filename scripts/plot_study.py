#!/usr/bin/env python3
"""The study's figures from a folder written by `grainflow collect` (apps/collect.hpp).

    python3 scripts/plot_study.py RESULTS [--out DIR] [--dpi N]

Reads RESULTS/results.csv (one row per sweep point, with its state),
RESULTS/fits.json (the study's three laws fitted by collect) and each run's
kept files RESULTS/<sweep>/<point>/ (summary.json, fields_panel.csv or
fields_panel.csv.gz), and writes PNGs to RESULTS/figures/ (or --out):

  q_vs_xdb.png            Q (+- Q_err) against X_db, a line per W (lateral
                          silo), with collect's fit Q0 (1 - a X_db) per W and
                          the study's 1 - 0.65 X_db through the same Q0
  q_scaling_lateral.png   the study's scalings: Q / (W/d)^(1.5 + X_db/2) and
                          Q / (1 - 0.65 X_db) against W/d, a line per X_db
                          (flat and on top of each other if they hold), and Q
                          against W/d on log axes with collect's fitted
                          C (W/d)^n (n annotated beside the study's) and Beverloo
  r1_vs_xdb.png           R1_mu_bar, R1_phi, R1_Tg against X_db, a line per W
  profiles_r1.png         V_x / V_x,max and V_y / V_y,max in R1 against y/W
                          (summary.json's region profile): every W at X_db 0.5,
                          every X_db at W 25 (the nearest values present otherwise)
  vmax_r1.png             R1_Vx_max (the study's V_max) and R1_Vy_max against X_db
  order_abc.png           S (+- S_err) in regions A, B, C against X_db > 0, a line per W
  coordination_abc.png    A_z, B_z, C_z against W/d, a line per X_db
  q_two_orifices.png      Q/Q_0 against L/d, a line per X_db, with the study's
                          exp(-0.1 (1 + X_db) (L/d)^0.1); the collapse against
                          s = (1 + X_db) (L/d)^c with the study's c and with
                          collect's fitted b, c
  r2_vs_l.png             R2_phi, R2_Tg against L/d, a line per X_db
  vy_above_base.png       V_y against x from fields_panel.csv, the grid row(s)
                          nearest y = 3, a line per L (two orifices, X_db 0.5)
  fields_<silo>_<f>.png   the study's field panels, a column per W (lateral)
                          or L (two orifices) at X_db 0.5, for f = phi, Omega,
                          Omega_fl, V (|V|), Tg, P, tau (|tau|), with the
                          silo's walls from summary.json's "walls"

Only rows whose state is "complete" are results. Every other row of the
figure's silo (incomplete, failed, missing, foreign) and every complete row
without the figure's value is named in the figure's note, below the axes,
and on stdout; a figure with no value to draw is skipped with a note.
Exit status 0 when every figure with data was written, 1 on an error (no
results.csv, a malformed file), 2 on bad arguments. Needs Debian's
python3-matplotlib (and its numpy).
"""

import argparse
import csv
import gzip
import json
import math
import os
import sys
import textwrap

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm, Normalize
    import numpy as np
except ImportError as e:  # pragma: no cover - depends on the machine
    # as scripts/plot_run.py: Debian's python3-matplotlib serves /usr/bin/python3 only
    debian = "/usr/bin/python3"
    if (os.path.exists(debian) and os.path.realpath(sys.executable) != os.path.realpath(debian)
            and not os.environ.get("GRAINFLOW_PLOT_REEXEC")):
        os.environ["GRAINFLOW_PLOT_REEXEC"] = "1"
        os.execv(debian, [debian] + sys.argv)
    sys.stderr.write("plot_study.py: error: cannot import matplotlib/numpy (%s) with %s; install Debian's "
                     "python3-matplotlib and run with /usr/bin/python3\n" % (e, sys.executable))
    sys.exit(1)


class StudyError(Exception):
    """A problem with the results folder's files (reported, exit status 1)."""


def note(msg):
    print("plot_study.py: " + msg)
    sys.stdout.flush()


# the study's values (docs/physics.md; the study's section 3 and conclusions)
STUDY_A = 0.65  # Q(X_db) / Q(0) = 1 - 0.65 X_db
STUDY_B, STUDY_C = 0.1, 0.1  # Q / Q_0 = exp(-0.1 (1 + X_db) (L/d)^0.1)
STUDY_PANEL_XDB = 0.5  # the field panels and the profiles over W
STUDY_PROFILE_W = 25.0  # the profiles over X_db
VY_ROW_Y = 3.0  # the height of the V_y(x) profile above the base
PHI_MIN = 0.05  # CoarseGrain's phi_min (docs/physics.md): ratio fields are 0 below it
Q_UNIT = "rho d^2 / sqrt(d/g)"


def n_study(x):
    return 1.5 + x / 2


# ---- reading ------------------------------------------------------------------------


def read_json(path):
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise StudyError("%s: not readable JSON: %s" % (path, e))


def to_float(s):
    try:
        return float(s) if s is not None and s.strip() != "" else math.nan
    except ValueError:
        return math.nan


class Row:
    """One row of results.csv: its words as given, its numbers as floats (NaN if empty)."""

    def __init__(self, d):
        self.d = d
        self.sweep, self.name, self.state = d.get("sweep", ""), d.get("name", ""), d.get("state", "")
        self.note = d.get("note", "")
        self.silo = d.get("silo", "")

    def __getitem__(self, k):
        return to_float(self.d.get(k))

    @property
    def complete(self):
        return self.state == "complete"

    def label(self):
        if self.silo == "base_orifices":
            return "L=%s X_db=%s" % (fmt(self["L"]), fmt(self["X_db"]))
        return "W=%s X_db=%s" % (fmt(self["W"]), fmt(self["X_db"]))

    def why(self):
        return self.state + (": " + self.note if self.note else "")


def fmt(v):
    return "?" if not math.isfinite(v) else ("%g" % v)


def read_results(path):
    if not os.path.exists(path):
        raise StudyError("%s does not exist (write it with grainflow collect DIR... --out RESULTS)" % path)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if not reader.fieldnames or "state" not in reader.fieldnames or "name" not in reader.fieldnames:
            raise StudyError("%s: no header with 'name' and 'state' (not collect's results.csv)" % path)
        return [Row(d) for d in reader]


def read_panel(run_dir):
    """(xs, ys, {column: 2D array [ny, nx]}) of fields_panel.csv[.gz]; None if absent."""
    for name, opener in (("fields_panel.csv", open), ("fields_panel.csv.gz", gzip.open)):
        p = os.path.join(run_dir, name)
        if not os.path.exists(p):
            continue
        try:
            with opener(p, "rt", newline="") as f:
                rows = list(csv.reader(f))
        except (OSError, EOFError) as e:
            raise StudyError("%s: not readable: %s" % (p, e))
        if not rows or rows[0][:2] != ["x", "y"]:
            raise StudyError("%s: the header must start 'x,y'" % p)
        header = rows[0]
        data = np.array([[to_float(c) for c in r] for r in rows[1:] if r], dtype=float)
        if data.ndim != 2 or data.shape[1] != len(header) or not len(data):
            raise StudyError("%s: not a table of %d columns" % (p, len(header)))
        xs, ys = np.unique(data[:, 0]), np.unique(data[:, 1])
        if len(xs) * len(ys) != len(data):
            raise StudyError("%s: %d rows are not a %d x %d grid" % (p, len(data), len(xs), len(ys)))
        order = np.lexsort((data[:, 0], data[:, 1]))  # y slowest, x fastest
        data = data[order]
        return xs, ys, {h: data[:, k].reshape(len(ys), len(xs)) for k, h in enumerate(header)}
    return None


# ---- figure helpers -------------------------------------------------------------------


def save(fig, out, name):
    path = os.path.join(out, name)
    tmp = path + ".partial.png"
    fig.savefig(tmp, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    os.replace(tmp, path)
    note("wrote " + path)
    return path


class Gaps:
    """The points a figure lacks, grouped by why: rows not complete, and
    complete rows without the figure's value."""

    def __init__(self):
        self.reasons = {}  # why -> [labels], in order of first appearance

    def add(self, row, why):
        g = self.reasons.setdefault(why, [])
        if row.label() not in g:
            g.append(row.label())

    @property
    def items(self):
        return [(w, g) for w, g in self.reasons.items()]

    def text(self):
        return ("not shown: " + "; ".join("%s (%d): %s" % (w, len(g), ", ".join(g)) for w, g in self.items)
                if self.reasons else "")


def annotate_gaps(fig, gaps, figname, width=110):
    if not gaps.items:
        return
    note("%s: %s" % (figname, gaps.text()))
    txt = textwrap.fill(gaps.text(), width)
    fig.text(0.01, -0.01, txt, ha="left", va="top", fontsize="x-small", color="0.25", wrap=False)


def valued(rows, cols, gaps, need_all=False):
    """The complete rows with a finite value of any (or every) column of cols;
    the others go into gaps."""
    out = []
    for r in rows:
        if not r.complete:
            gaps.add(r, r.why())
            continue
        have = [math.isfinite(r[c]) for c in cols]
        if (all(have) if need_all else any(have)):
            out.append(r)
            if not all(have):
                gaps.add(r, "complete, no " + ", ".join(c for c, h in zip(cols, have) if not h))
        else:
            gaps.add(r, "complete, no " + " / ".join(cols))
    return out


def by(rows, key):
    g = {}
    for r in rows:
        v = r[key]
        if math.isfinite(v):
            g.setdefault(v, []).append(r)
    return dict(sorted(g.items()))


def colours(n):
    cmap = plt.get_cmap("viridis" if n > 1 else "tab10")
    return [cmap(0.9 * k / max(n - 1, 1)) for k in range(n)]


def errbar_series(ax, rows, xkey, ykey, ekey, colour, label, marker="o", ls="-"):
    rows = sorted((r for r in rows if math.isfinite(r[ykey]) and math.isfinite(r[xkey])), key=lambda r: r[xkey])
    if not rows:
        return False
    x = np.array([r[xkey] for r in rows])
    y = np.array([r[ykey] for r in rows])
    e = np.array([r[ekey] for r in rows]) if ekey else None
    if e is not None:
        e = np.where(np.isfinite(e), e, 0.0)
    ax.errorbar(x, y, yerr=e, color=colour, marker=marker, ls=ls, ms=5, lw=1.3, capsize=3, label=label)
    return True


def fit_entry(fits, law, key, value):
    for e in (fits or {}).get(law, []) or []:
        if isinstance(e, dict) and isinstance(e.get(key), (int, float)) and abs(e[key] - value) < 1e-9:
            return e
    return None


def pv(e, k):
    """(value, error) of a fitted parameter {"value", "error"}."""
    p = e.get(k) if isinstance(e, dict) else None
    if isinstance(p, dict) and isinstance(p.get("value"), (int, float)):
        err = p.get("error")
        return float(p["value"]), float(err) if isinstance(err, (int, float)) else math.nan
    return None


# ---- the figures of the side-wall silo --------------------------------------------------


def fig_q_vs_xdb(rows, fits, out, dpi):
    gaps = Gaps()
    ok = valued(rows, ["Q"], gaps)
    if not ok:
        return skip("q_vs_xdb.png", gaps)
    groups = by(ok, "W")
    fig, ax = plt.subplots(figsize=(7, 5), dpi=dpi, layout="constrained")
    xs = np.linspace(0, 1, 50)
    for (W, g), c in zip(groups.items(), colours(len(groups))):
        errbar_series(ax, g, "X_db", "Q", "Q_err", c, "W/d = %g" % W)
        e = fit_entry(fits, "linear_in_X_db", "W", W)
        if e and pv(e, "Q0") and pv(e, "a"):
            q0, a = pv(e, "Q0")[0], pv(e, "a")
            ax.plot(xs, q0 * (1 - a[0] * xs), "--", color=c, lw=1,
                    label="  fit Q0 (1 - a X_db): a = %.3g +- %.2g" % (a[0], a[1]))
            ax.plot(xs, q0 * (1 - STUDY_A * xs), ":", color=c, lw=1.2)
    ax.plot([], [], "k:", lw=1.2, label="study: Q0 (1 - 0.65 X_db), Q0 of the fit")
    ax.set_xlabel("dumbbell fraction X_db")
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylabel("Q [%s]" % Q_UNIT)
    ax.set_title("side-wall orifice: flow rate against X_db (error bars: block error)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    annotate_gaps(fig, gaps, "q_vs_xdb.png")
    return save(fig, out, "q_vs_xdb.png")


def skip(name, gaps, why="no complete run has its values"):
    note("skip %s: %s%s" % (name, why, ("; " + gaps.text()) if gaps.items else ""))
    return None


def fig_q_scaling(rows, fits, out, dpi):
    gaps = Gaps()
    ok = valued(rows, ["Q"], gaps)
    if not ok:
        return skip("q_scaling_lateral.png", gaps)
    groups = by(ok, "X_db")
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.2), dpi=dpi, layout="constrained")
    cs = colours(len(groups))
    for (X, g), c in zip(groups.items(), cs):
        g = sorted(g, key=lambda r: r["W"])
        W = np.array([r["W"] for r in g])
        Q = np.array([r["Q"] for r in g])
        E = np.array([r["Q_err"] if math.isfinite(r["Q_err"]) else 0.0 for r in g])
        e = fit_entry(fits, "power_law_in_W", "X_db", X)
        lab = "X_db = %g" % X
        if e and pv(e, "n"):
            n, dn = pv(e, "n")
            lab += ": n = %.3g +- %.2g (study %.3g)" % (n, dn, n_study(X))
        s = W ** n_study(X)
        axes[0].errorbar(W, Q / s, yerr=E / s, color=c, marker="o", capsize=3, label=lab)
        f = 1 - STUDY_A * X
        axes[1].errorbar(W, Q / f, yerr=E / f, color=c, marker="o", capsize=3, label="X_db = %g" % X)
        axes[2].errorbar(W, Q, yerr=E, color=c, marker="o", ls="none", capsize=3, label="X_db = %g" % X)
        if e and pv(e, "n") and pv(e, "C"):
            ww = np.linspace(W.min(), W.max(), 50)
            axes[2].plot(ww, pv(e, "C")[0] * ww ** pv(e, "n")[0], "-", color=c, lw=1,
                         label="  fit C (W/d)^n, n = %.3g" % pv(e, "n")[0])
    bev = (fits or {}).get("beverloo_discs")
    if isinstance(bev, dict) and pv(bev, "C") and pv(bev, "k") and 0.0 in groups:
        ww = np.linspace(min(r["W"] for r in groups[0.0]), max(r["W"] for r in groups[0.0]), 50)
        k = pv(bev, "k")
        axes[2].plot(ww, pv(bev, "C")[0] * np.clip(ww - k[0], 0, None) ** 1.5, "k--", lw=1,
                     label="Beverloo, discs: k = %.3g +- %.2g (study 1)" % k)
    axes[0].set_ylabel("Q / (W/d)^(1.5 + X_db/2) [%s]" % Q_UNIT)
    axes[0].set_title("the study's Q ~ (W/d)^(1.5 + X_db/2):\neach X_db flat in W if it holds")
    axes[1].set_ylabel("Q / (1 - 0.65 X_db) [%s]" % Q_UNIT)
    axes[1].set_title("the study's Q ~ 1 - 0.65 X_db:\nthe X_db on top of each other if it holds")
    axes[2].set_ylabel("Q [%s]" % Q_UNIT)
    axes[2].set_title("Q against W/d with collect's fits (fits.json)")
    axes[2].set_xscale("log")
    axes[2].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("orifice width W/d")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="x-small")
    annotate_gaps(fig, gaps, "q_scaling_lateral.png", 170)
    return save(fig, out, "q_scaling_lateral.png")


def fig_panels_against(rows, out, dpi, name, xkey, group_key, panels, title, xlabel, group_label, study=None):
    """One panel per (column, error column, y label), x = xkey, a line per group_key."""
    gaps = Gaps()
    ok = valued(rows, [p[0] for p in panels], gaps)
    if not ok:
        return skip(name, gaps)
    groups = by(ok, group_key)
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), dpi=dpi, layout="constrained",
                             squeeze=False)
    for ax, (col, ecol, ylabel) in zip(axes[0], panels):
        drawn = False
        for (v, g), c in zip(groups.items(), colours(len(groups))):
            drawn |= errbar_series(ax, g, xkey, col, ecol, c, group_label % v)
        if not drawn:
            ax.text(0.5, 0.5, "no %s in any complete run" % col, transform=ax.transAxes, ha="center")
        elif study and col in study:
            ax.text(0.02, 0.02, "study: " + study[col], transform=ax.transAxes, fontsize="x-small", va="bottom")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(col, fontsize="small")
        if xkey == "X_db":
            ax.set_xlim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        if drawn:
            ax.legend(fontsize="x-small")
    fig.suptitle(title)
    annotate_gaps(fig, gaps, name, 60 * len(panels))
    return save(fig, out, name)


def region_profile(summary, region, W):
    """[(y/W, V_x/V_x,max, V_y/V_y,max)] of a region's profile in summary.json
    (y from the profile's origin, the base in the study scenes)."""
    try:
        regs = summary["observers"]["region_stats"]["regions"]
    except (KeyError, TypeError):
        return None
    for r in regs:
        if r.get("name") == region and isinstance(r.get("profile"), dict):
            pts = []
            origin = r["profile"].get("origin", 0.0)
            for b in r["profile"].get("bins", []):
                # y/W from the bin's centre: the profile's own "normalised"
                # uses the scene's scale, which is W in the study scenes only
                y = (b["centre"] - origin) / W if isinstance(b.get("centre"), (int, float)) and W > 0 else b.get("normalised")
                vals = [y, b.get("vx_normalised"), b.get("vy_normalised")]
                if all(isinstance(v, (int, float)) for v in vals):
                    pts.append(tuple(float(v) for v in vals))
            return pts or None
    return None


def nearest(values, want):
    values = sorted(set(values))
    return min(values, key=lambda v: (abs(v - want), -v)) if values else None


def fig_profiles(rows, results, out, dpi):
    gaps = Gaps()
    have = []
    for r in rows:
        if not r.complete:
            gaps.add(r, r.why())
            continue
        s = read_json(os.path.join(results, r.sweep, r.name, "summary.json"))
        p = region_profile(s, "R1", r["W"]) if s else None
        if p:
            have.append((r, p))
        else:
            gaps.add(r, "complete, no R1 profile in summary.json" if s else "complete, no summary.json kept")
    if not have:
        return skip("profiles_r1.png", gaps)
    X = nearest([r["X_db"] for r, _ in have], STUDY_PANEL_XDB)
    W = nearest([r["W"] for r, _ in have], STUDY_PROFILE_W)
    sets = [("every W at X_db = %g" % X, [(r, p) for r, p in have if r["X_db"] == X], "W", "W/d = %g"),
            ("every X_db at W/d = %g" % W, [(r, p) for r, p in have if r["W"] == W], "X_db", "X_db = %g")]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5), dpi=dpi, layout="constrained")
    for k, (title, sel, key, lab) in enumerate(sets):
        sel = sorted(sel, key=lambda t: t[0][key])
        for (r, p), c in zip(sel, colours(len(sel))):
            p = np.array(p)
            axes[k, 0].plot(p[:, 0], p[:, 1], "o-", color=c, ms=4, label=lab % r[key])
            axes[k, 1].plot(p[:, 0], p[:, 2], "o-", color=c, ms=4, label=lab % r[key])
        for j, comp in enumerate(("x", "y")):
            ax = axes[k, j]
            ax.set_xlabel("height above the base / orifice width, y/W")
            ax.set_ylabel("V_%s / V_%s,max in R1" % (comp, comp))
            ax.set_title("%s (self-similar if the curves coincide)" % title, fontsize="small")
            ax.grid(alpha=0.3)
            ax.legend(fontsize="x-small")
    fig.suptitle("normalised velocity profiles beside the side-wall orifice (R1; summary.json's profile bins)")
    annotate_gaps(fig, gaps, "profiles_r1.png", 120)
    return save(fig, out, "profiles_r1.png")


# ---- the figures of the two-orifice silo ------------------------------------------------


def q_over_q0(rows, gaps):
    """{X_db: [(L, Q/Q0, error, row)]}, Q0 the same X_db's L = 0 run; errors
    in quadrature, as collect's two_orifice_collapse."""
    ok = valued(rows, ["Q"], gaps)
    q0 = {r["X_db"]: r for r in ok if r["L"] == 0}
    out = {}
    for r in ok:
        z = q0.get(r["X_db"])
        if z is None:
            gaps.add(r, "complete, no complete L = 0 run at its X_db")
            continue
        ratio = r["Q"] / z["Q"]
        rel = [r["Q_err"] / r["Q"], z["Q_err"] / z["Q"]] if r is not z else [0.0, 0.0]
        err = ratio * math.hypot(*[v if math.isfinite(v) else 0.0 for v in rel])
        out.setdefault(r["X_db"], []).append((r["L"], ratio, err, r))
    return {X: sorted(v, key=lambda t: t[0]) for X, v in sorted(out.items())}


def fig_two_orifices_q(rows, fits, out, dpi):
    gaps = Gaps()
    data = q_over_q0(rows, gaps)
    if not data:
        return skip("q_two_orifices.png", gaps)
    col = (fits or {}).get("two_orifice_collapse")
    b = pv(col, "b") if isinstance(col, dict) else None
    c = pv(col, "c") if isinstance(col, dict) else None
    fig, axes = plt.subplots(1, 3, figsize=(17, 5), dpi=dpi, layout="constrained")
    # the study's curve over the sweep's L, complete runs or not (rows hold every run)
    Lmax = max([t[0] for v in data.values() for t in v] +
               [r["L"] for r in rows if math.isfinite(r["L"])])
    ll = np.linspace(0, max(Lmax, 1e-9), 200)
    for (X, pts), cc in zip(data.items(), colours(len(data))):
        L = np.array([t[0] for t in pts])
        y = np.array([t[1] for t in pts])
        e = np.array([t[2] for t in pts])
        axes[0].errorbar(L, y, yerr=e, color=cc, marker="o", capsize=3, label="X_db = %g" % X)
        axes[0].plot(ll, np.exp(-STUDY_B * (1 + X) * ll ** STUDY_C), ":", color=cc, lw=1.2)
        axes[1].errorbar((1 + X) * L ** STUDY_C, y, yerr=e, color=cc, marker="o", ls="none", capsize=3,
                         label="X_db = %g" % X)
        if b and c:
            axes[2].errorbar((1 + X) * L ** c[0], y, yerr=e, color=cc, marker="o", ls="none", capsize=3,
                             label="X_db = %g" % X)
    axes[0].plot([], [], "k:", label="study: exp(-0.1 (1 + X_db) (L/d)^0.1)")
    s = np.linspace(0, 2 * max(Lmax, 1) ** STUDY_C, 100)
    axes[1].plot(s, np.exp(-STUDY_B * s), "k-", lw=1.2, label="study: exp(-0.1 s)")
    axes[0].set_xlabel("distance between the orifices L/d")
    axes[0].set_title("two base orifices (W/d = 20 in the study): Q / Q_0")
    axes[1].set_xlabel("s = (1 + X_db) (L/d)^0.1 (the study's c)")
    axes[1].set_title("the study's collapse: one curve if it holds")
    if b and c:
        s2 = np.linspace(0, 2 * max(Lmax, 1) ** c[0], 100)
        axes[2].plot(s2, np.exp(-b[0] * s2), "k-", lw=1.2,
                     label="fit: exp(-b s), b = %.3g +- %.2g, c = %.3g +- %.2g" % (b[0], b[1], c[0], c[1]))
        axes[2].set_xlabel("s = (1 + X_db) (L/d)^c (collect's fitted c)")
        axes[2].set_title("collect's fit (fits.json two_orifice_collapse)")
    else:
        axes[2].text(0.5, 0.5, "no two_orifice_collapse in fits.json\n(fewer than 3 points with a Q_0)",
                     transform=axes[2].transAxes, ha="center")
        note("q_two_orifices.png: no two_orifice_collapse fit in fits.json")
    for ax in axes:
        ax.set_ylabel("Q / Q_0 (Q_0: the same X_db at L = 0)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="x-small")
    annotate_gaps(fig, gaps, "q_two_orifices.png", 170)
    return save(fig, out, "q_two_orifices.png")


def base_gaps(walls):
    """The orifices of the base: the x intervals at the base's height between its segments."""
    if not walls:
        return []
    horiz = [w for w in walls if abs(w[1] - w[3]) < 1e-9]
    if not horiz:
        return []
    y0 = min(w[1] for w in horiz)
    segs = sorted((min(w[0], w[2]), max(w[0], w[2])) for w in horiz if abs(w[1] - y0) < 1e-9)
    return [(a[1], b[0]) for a, b in zip(segs, segs[1:]) if b[0] - a[1] > 1e-9]


def row_profile(ys, field, y):
    """The mean of a field's grid rows nearest the height y (two rows when y
    lies half-way), and their heights."""
    dist = np.abs(ys - y)
    sel = np.nonzero(dist <= dist.min() + 1e-9)[0]
    return field[sel].mean(axis=0), ys[sel]


def fig_vy_above_base(rows, results, out, dpi):
    gaps = Gaps()
    curves = []
    for r in rows:
        if abs(r["X_db"] - STUDY_PANEL_XDB) > 1e-9:
            continue
        if not r.complete:
            gaps.add(r, r.why())
            continue
        d = os.path.join(results, r.sweep, r.name)
        f = read_panel(d)
        if f is None:
            gaps.add(r, "complete, no fields_panel.csv")
            continue
        xs, ys, F = f
        if "velocity_y" not in F:
            gaps.add(r, "complete, no velocity_y in fields_panel.csv")
            continue
        vy, at = row_profile(ys, F["velocity_y"], VY_ROW_Y)
        s = read_json(os.path.join(d, "summary.json")) or {}
        curves.append((r, xs, vy, at, base_gaps(s.get("walls"))))
    if not curves:
        return skip("vy_above_base.png", gaps, "no complete two-orifice run at X_db = %g with fields" % STUDY_PANEL_XDB)
    curves.sort(key=lambda t: t[0]["L"])
    fig, ax = plt.subplots(figsize=(8, 5), dpi=dpi, layout="constrained")
    rows_used = sorted({float(y) for c in curves for y in c[3]})
    lo = 0.0
    for (r, xs, vy, _, orifices), c in zip(curves, colours(len(curves))):
        ax.plot(xs, vy, "-", color=c, lw=1.4, label="L/d = %g" % r["L"])
        lo = min(lo, float(np.nanmin(vy)))
    span = abs(lo) if lo < 0 else 1.0
    for k, ((r, _, _, _, orifices), c) in enumerate(zip(curves, colours(len(curves)))):
        for a, b in orifices:  # the orifices, a bar per L below the curves
            ax.plot([a, b], [lo - 0.04 * span * (k + 1)] * 2, "-", color=c, lw=3, solid_capstyle="butt")
    ax.axhline(0, color="0.5", lw=0.6)
    ax.set_xlabel("x [d]")
    ax.set_ylabel("V_y [sqrt(g d)]")
    ax.set_title("vertical velocity above the base, y = %s d (fields_panel.csv), X_db = %g\n"
                 "bars: the orifices of each L (summary.json's walls)"
                 % (" and ".join("%g" % y for y in rows_used), STUDY_PANEL_XDB), fontsize="small")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small")
    annotate_gaps(fig, gaps, "vy_above_base.png")
    return save(fig, out, "vy_above_base.png")


# ---- the field panels ---------------------------------------------------------------------

# (file suffix, column of fields_panel.csv, title, unit, colormap, signed, ratio field)
PANEL_FIELDS = [
    ("phi", "phi", "area fraction phi", "1", "viridis", False, False),
    ("Omega", "omega", "rotational velocity Omega", "sqrt(g/d)", "RdBu_r", True, True),
    ("Omega_fl", "omega_fluct", "rotational velocity fluctuation Omega_fl", "g/d", "plasma", False, True),
    ("V", "speed", "velocity |V|", "sqrt(g d)", "plasma", False, True),
    ("Tg", "granular_temperature", "granular temperature T_g", "g d", "plasma", False, True),
    ("P", "pressure", "pressure P", "rho g d", "plasma", False, False),
    ("tau", "shear_stress", "shear stress |tau|", "rho g d", "plasma", False, False),
]


def fig_field_panels(rows, results, out, dpi, silo, key):
    """One figure per field, a column per value of key (W or L), at X_db 0.5."""
    sel = sorted((r for r in rows if abs(r["X_db"] - STUDY_PANEL_XDB) < 1e-9), key=lambda r: r[key])
    cols = []  # (row, panel or None, walls, why)
    gaps = Gaps()
    for r in sel:
        if not r.complete:
            cols.append((r, None, None, r.why()))
            gaps.add(r, r.why())
            continue
        d = os.path.join(results, r.sweep, r.name)
        f = read_panel(d)
        if f is None:
            cols.append((r, None, None, "no fields_panel.csv"))
            gaps.add(r, "complete, no fields_panel.csv")
            continue
        s = read_json(os.path.join(d, "summary.json")) or {}
        w = s.get("walls")
        if not w:
            gaps.add(r, "complete, no walls in summary.json (not drawn)")
        cols.append((r, f, w, ""))
    written = []
    if not any(c[1] for c in cols):
        skip("fields_%s_*.png" % silo, gaps, "no complete run at X_db = %g with fields" % STUDY_PANEL_XDB)
        return written
    for suffix, column, title, unit, cmap, signed, ratio in PANEL_FIELDS:
        vals = []
        for r, f, _, _ in cols:
            if f and column in f[2]:
                z = f[2][column]
                if ratio and "phi" in f[2]:
                    z = np.where(f[2]["phi"] >= PHI_MIN, z, np.nan)
                vals.append(z[np.isfinite(z)])
        allv = np.concatenate(vals) if vals else np.array([])
        if not len(allv):
            note("skip fields_%s_%s.png: no column %s in any fields_panel.csv" % (silo, suffix, column))
            continue
        if signed:
            m = float(np.percentile(np.abs(allv), 99)) or 1.0
            norm = Normalize(-m, m)
        else:
            pos = allv[allv > 0]
            hi = float(np.percentile(allv, 99.5)) if len(allv) else 1.0
            if suffix in ("Tg", "Omega_fl") and len(pos) and hi / max(np.percentile(pos, 1), 1e-300) > 100:
                norm = LogNorm(max(float(np.percentile(pos, 1)), hi * 1e-4), hi)
            else:
                norm = Normalize(min(0.0, float(allv.min())), hi if hi > 0 else 1.0)
        n = len(cols)
        ref = next(c[1] for c in cols if c[1])
        xs, ys = ref[0], ref[1]
        aspect = (ys[-1] - ys[0] + 1) / (xs[-1] - xs[0] + 1)
        w = min(3.2, 16.0 / n)
        fig, axes = plt.subplots(1, n, figsize=(w * n + 1.2, min(max(w * aspect, 2.5), 9.0) + 1.0), dpi=dpi,
                                 layout="constrained", squeeze=False, sharey=True)
        im = None
        for ax, (r, f, walls, why) in zip(axes[0], cols):
            ax.set_title("%s/d = %g" % (key, r[key]), fontsize="small")
            if not f or column not in f[2]:
                # an empty axis the size of the others, naming why
                ax.text(0.5, 0.5, "%s/d = %g\n%s" % (key, r[key], why or "no " + column), transform=ax.transAxes,
                        ha="center", va="center", fontsize="x-small", wrap=True)
                ax.set_xlim(xs[0], xs[-1])  # y: shared with the maps
                ax.set_aspect("equal")
                ax.set_xticks([])
                continue
            fx, fy, F = f
            h = fx[1] - fx[0] if len(fx) > 1 else 1.0
            ext = [fx[0] - h / 2, fx[-1] + h / 2, fy[0] - h / 2, fy[-1] + h / 2]
            z = F[column]
            if ratio and "phi" in F:
                z = np.where(F["phi"] >= PHI_MIN, z, np.nan)
            im = ax.imshow(np.ma.masked_invalid(z), origin="lower", extent=ext, cmap=cmap, norm=norm,
                           interpolation="nearest", aspect="equal")
            xl, yl = [ext[0], ext[1]], [min(0.0, ext[2]), ext[3]]
            if walls:
                segs = [[(s[0], s[1]), (s[2], s[3])] for s in walls]
                ax.add_collection(LineCollection(segs, colors="k", linewidths=1.5))
                # the view: the grid and the walls beside it (the walls reach far above the grid)
                for s in walls:
                    for x in (s[0], s[2]):
                        if ext[0] - 15 <= x <= ext[1] + 15:
                            xl = [min(xl[0], x - 1), max(xl[1], x + 1)]
            ax.set_xlim(*xl)
            ax.set_ylim(yl[0] - 1, yl[1])
            ax.set_xlabel("x [d]")
        axes[0, 0].set_ylabel("y [d]")
        if im is not None:
            fig.colorbar(im, ax=axes[0].tolist(), label="%s [%s]" % (title, unit), shrink=0.8)
        fig.suptitle("%s, %s silo, X_db = %g (fields_panel.csv; walls: summary.json)"
                     % (title, "side-wall" if silo == "lateral" else "two-orifice", STUDY_PANEL_XDB))
        name = "fields_%s_%s.png" % (silo, suffix)
        annotate_gaps(fig, gaps, name, 30 * n + 20)
        written.append(save(fig, out, name))
    return written


# ---- main ---------------------------------------------------------------------------------


def main(argv):
    ap = argparse.ArgumentParser(prog="plot_study.py", description="The study's figures from grainflow collect's folder.")
    ap.add_argument("results", metavar="RESULTS", help="the folder written by grainflow collect --out RESULTS")
    ap.add_argument("--out", help="where the PNGs go (default RESULTS/figures)")
    ap.add_argument("--dpi", type=int, default=110, help="resolution of the PNGs (default 110)")
    a = ap.parse_args(argv)
    if a.dpi < 20 or a.dpi > 1200:
        sys.stderr.write("plot_study.py: error: --dpi must be in [20, 1200], got %d\n" % a.dpi)
        return 2
    if not os.path.isdir(a.results):
        sys.stderr.write("plot_study.py: error: RESULTS '%s' is not a directory\n" % a.results)
        return 1
    try:
        rows = read_results(os.path.join(a.results, "results.csv"))
        fits = read_json(os.path.join(a.results, "fits.json"))
    except StudyError as e:
        sys.stderr.write("plot_study.py: error: %s\n" % e)
        return 1
    if fits is None:
        note("no fits.json: the figures show no fitted laws")
    states = {}
    for r in rows:
        states[r.state] = states.get(r.state, 0) + 1
    note("results.csv: %d points (%s)" % (len(rows), ", ".join("%s %d" % kv for kv in sorted(states.items()))))
    for r in rows:
        if not r.complete:
            note("  not a result: %s/%s (%s)" % (r.sweep, r.name, r.why()))
    out = a.out or os.path.join(a.results, "figures")
    os.makedirs(out, exist_ok=True)
    lat = [r for r in rows if r.silo == "lateral"]
    two = [r for r in rows if r.silo == "base_orifices"]
    R = a.results
    jobs = []
    if lat:
        jobs += [
            lambda: fig_q_vs_xdb(lat, fits, out, a.dpi),
            lambda: fig_q_scaling(lat, fits, out, a.dpi),
            lambda: fig_panels_against(lat, out, a.dpi, "r1_vs_xdb.png", "X_db", "W",
                                       [("R1_mu_bar", None, "mu_bar = |tau| / P in R1"),
                                        ("R1_phi", "R1_phi_err", "area fraction phi in R1"),
                                        ("R1_Tg", "R1_Tg_err", "granular temperature T_g in R1 [rho g d^3]")],
                                       "beside the side-wall orifice (R1) against X_db", "dumbbell fraction X_db",
                                       "W/d = %g", {"R1_mu_bar": "rises with X_db (at W/d = 25)",
                                                    "R1_phi": "falls with X_db", "R1_Tg": "falls with X_db"}),
            lambda: fig_profiles(lat, R, out, a.dpi),
            lambda: fig_panels_against(lat, out, a.dpi, "vmax_r1.png", "X_db", "W",
                                       [("R1_Vx_max", None, "V_max = max |V_x| of R1's profile [sqrt(g d)]"),
                                        ("R1_Vy_max", None, "max |V_y| of R1's profile [sqrt(g d)]")],
                                       "the largest bin velocity in R1 against X_db", "dumbbell fraction X_db",
                                       "W/d = %g", {"R1_Vx_max": "V_max falls with X_db"}),
            # S measures the dumbbells: none at X_db = 0 (said in the title)
            lambda: fig_panels_against([r for r in lat if not r["X_db"] == 0], out, a.dpi, "order_abc.png", "X_db", "W",
                                       [("A_S", "A_S_err", "order parameter S in A (beside the orifice)"),
                                        ("B_S", "B_S_err", "order parameter S in B (slightly away)"),
                                        ("C_S", "C_S_err", "order parameter S in C (bulk)")],
                                       "orientational order of the dumbbells against X_db (no dumbbells, no S, at X_db = 0)",
                                       "dumbbell fraction X_db", "W/d = %g",
                                       {"A_S": "falls with X_db", "B_S": "almost unaffected by X_db",
                                        "C_S": "rises with X_db"}),
            lambda: fig_panels_against(lat, out, a.dpi, "coordination_abc.png", "W", "X_db",
                                       [("A_z", "A_z_err", "coordination in A [contacts per body]"),
                                        ("B_z", "B_z_err", "coordination in B [contacts per body]"),
                                        ("C_z", "C_z_err", "coordination in C [contacts per body]")],
                                       "coordination in the regions A, B, C against W/d (the study: X_db = 0.5)",
                                       "orifice width W/d", "X_db = %g"),
            lambda: fig_field_panels(lat, R, out, a.dpi, "lateral", "W"),
        ]
    else:
        note("no side-wall (lateral) rows in results.csv: its figures skipped")
    if two:
        jobs += [
            lambda: fig_two_orifices_q(two, fits, out, a.dpi),
            lambda: fig_panels_against(two, out, a.dpi, "r2_vs_l.png", "L", "X_db",
                                       [("R2_phi", "R2_phi_err", "area fraction phi in R2"),
                                        ("R2_Tg", "R2_Tg_err", "granular temperature T_g in R2 [rho g d^3]")],
                                       "above one base orifice (R2) against L/d", "distance between the orifices L/d",
                                       "X_db = %g", {"R2_phi": "varies little with L/d, falls with X_db",
                                                     "R2_Tg": "falls with X_db at every L/d"}),
            lambda: fig_vy_above_base(two, R, out, a.dpi),
            lambda: fig_field_panels(two, R, out, a.dpi, "two_orifices", "L"),
        ]
    else:
        note("no two-orifice (base_orifices) rows in results.csv: its figures skipped")
    errors = []
    for job in jobs:
        try:
            job()
        except (StudyError, OSError) as e:
            errors.append(str(e))
    for e in errors:
        sys.stderr.write("plot_study.py: error: %s\n" % e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
