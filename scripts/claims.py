#!/usr/bin/env python3
"""The study's claims, one by one, against a `grainflow collect` results folder
(docs/reproduction.md): each claim's test, our number with its error, and a
verdict, as a Markdown table.

  scripts/claims.py RESULTS                    print the table
  scripts/claims.py RESULTS --update DOC.md    replace the tables between the
                                               markers <!-- claims:begin --> and
                                               <!-- claims:end -->, <!-- runs:begin -->
                                               and <!-- runs:end --> in DOC.md

The verdicts follow fixed rules, so that they can be checked and rerun:
- a trend ("Q decreases with X_db"): the weighted least-squares slope of the
  quantity against the variable, with its error from the points' errors
  (scaled by sqrt(chi^2/dof) when that exceeds 1, so that scatter beyond the
  errors widens it). agree: the slope has the claimed sign at more than
  2 sigma; disagree: the opposite sign at more than 2 sigma; inconclusive
  otherwise. A claim made "at every W" (or L) is tested at each and agrees
  only if every one agrees; any disagreement makes it disagree.
- a value ("n = 1.5 + X_db/2"): z = (ours - study) / our error, the error
  widened by sqrt(chi^2/dof) when that exceeds 1. agree: |z| <= 2;
  disagree: |z| > 3; inconclusive between. A fit with chi^2/dof > 3 is
  said not to describe its points, whatever its parameter.
- "almost unaffected" / "varies slightly": agree if the change over the
  range is below the stated threshold or not significant at 2 sigma.
- fewer than the points a test needs: pending.
"""
import csv
import gzip
import json
import math
import pathlib
import re
import sys


def load(results):
    rows = list(csv.DictReader(open(results / "results.csv")))
    fits = json.loads((results / "fits.json").read_text()) if (results / "fits.json").exists() else {}
    return rows, fits


def num(r, k):
    try:
        v = float(r.get(k, ""))
        return v if math.isfinite(v) else None
    except ValueError:
        return None


def slope(xs, ys, es):
    """Weighted straight line: (slope, error) with the error scaled by
    sqrt(chi2/dof) when > 1; None with fewer than 2 points."""
    pts = [(x, y, e) for x, y, e in zip(xs, ys, es) if x is not None and y is not None and e is not None and e > 0]
    if len(pts) < 2:
        return None
    w = [1 / e ** 2 for _, _, e in pts]
    S = sum(w)
    Sx = sum(wi * x for wi, (x, _, _) in zip(w, pts))
    Sy = sum(wi * y for wi, (_, y, _) in zip(w, pts))
    Sxx = sum(wi * x * x for wi, (x, _, _) in zip(w, pts))
    Sxy = sum(wi * x * y for wi, (x, y, _) in zip(w, pts))
    D = S * Sxx - Sx * Sx
    if D <= 0:
        return None
    b = (S * Sxy - Sx * Sy) / D
    a = (Sxx * Sy - Sx * Sxy) / D
    err = math.sqrt(S / D)
    dof = len(pts) - 2
    if dof > 0:
        chi2 = sum(wi * (y - a - b * x) ** 2 for wi, (x, y, _) in zip(w, pts))
        err *= math.sqrt(max(1.0, chi2 / dof))
    return b, err, len(pts)


def fmt(v, e=None, digits=3):
    if v is None:
        return "–"
    if e is None:
        return f"{v:.{digits}g}"
    return f"{v:.{digits}g} ± {e:.2g}"


def trend_verdict(s, sign):
    if s is None:
        return "pending"
    b, e, _ = s
    z = b / e if e > 0 else 0
    if sign * z > 2:
        return "agree"
    if sign * z < -2:
        return "disagree"
    return "inconclusive"


def combine(verdicts):
    v = [x for x in verdicts if x != "pending"]
    if not v:
        return "pending"
    if "disagree" in v:
        return "disagree"
    if all(x == "agree" for x in v) and len(v) == len(verdicts):
        return "agree"
    if all(x == "agree" for x in v):
        return "agree (so far)"
    return "inconclusive"


def value_verdict(ours, err, study, chi2_per_dof=None):
    """z against the study's value, our error widened by sqrt(chi^2/dof) when
    the points scatter beyond their errors (as the trends' are)."""
    if ours is None or err is None or not err > 0:
        return "pending", None
    if chi2_per_dof is not None and chi2_per_dof > 1:
        err *= math.sqrt(chi2_per_dof)
    z = (ours - study) / err
    return ("agree" if abs(z) <= 2 else "disagree" if abs(z) > 3 else "inconclusive"), z


def claims(rows, fits):
    done = [r for r in rows if r["state"] == "complete"]
    lat = [r for r in done if r["silo"] == "lateral"]
    two = [r for r in done if r["silo"] == "base_orifices"]
    out = []

    def per(group, by, x, y, ey, sign):
        """a trend in y against x within each value of `by`: per-group verdicts and text"""
        vals = sorted({num(r, by) for r in group if num(r, by) is not None})
        parts, verdicts = [], []
        for v in vals:
            g = [r for r in group if num(r, by) == v]
            # without errors every point weighs the same and the error comes
            # from the scatter (slope() scales it by sqrt(chi2/dof))
            s = slope([num(r, x) for r in g], [num(r, y) for r in g], [num(r, ey) if ey else 1e-9 for r in g])
            verdicts.append(trend_verdict(s, sign) if len(g) >= 3 else "pending")
            if s:
                parts.append(f"{by} {v:g}: {fmt(s[0], s[1])} ({s[2]} runs)")
        return combine(verdicts) if verdicts else "pending", "; ".join(parts) or "no complete runs"

    def add(section, claim, test, ours, verdict, why=""):
        out.append((section, claim, test, ours, verdict, why))

    S1 = "side wall"
    v, t = per(lat, "W", "X_db", "Q", "Q_err", -1)
    add(S1, "Q decreases with X_db at every W", "slope dQ/dX_db per W", t, v)
    # the power law
    parts, verdicts = [], []
    for law in fits.get("power_law_in_W", []):
        vv, z = value_verdict(law["n"]["value"], law["n"]["error"], law["n_study"], law["chi2_per_dof"])
        verdicts.append("inconclusive" if law["chi2_per_dof"] > 3 and vv == "agree" else vv)
        parts.append(f"X_db {law['X_db']:g}: n = {fmt(law['n']['value'], law['n']['error'])} vs {law['n_study']:g} "
                     f"(z = {z:+.1f}, chi²/dof {law['chi2_per_dof']:.2g})" if z is not None else f"X_db {law['X_db']:g}: –")
    v = combine(verdicts) if verdicts else "pending"
    add(S1, "Q ∝ (W/d)^(1.5 + X_db/2) at every X_db", "n of Q = C (W/d)^n per X_db against 1.5 + X_db/2",
        "; ".join(parts) or "fewer than 3 widths per X_db", v + (" (so far)" if v == "agree" and len(verdicts) < 5 else ""))
    bev = fits.get("beverloo_discs")
    if bev:
        vv, z = value_verdict(bev["k"]["value"], bev["k"]["error"], 1.0, bev["chi2_per_dof"])
        add(S1, "discs follow Beverloo's (W/d - k)^(3/2) with k = 1", "k of the Beverloo fit, X_db = 0",
            f"k = {fmt(bev['k']['value'], bev['k']['error'])} (z = {z:+.1f}), chi²/dof {bev['chi2_per_dof']:.2g}", vv)
    else:
        add(S1, "discs follow Beverloo's (W/d - k)^(3/2) with k = 1", "k of the Beverloo fit, X_db = 0",
            "fewer than 3 disc widths", "pending")
    parts, verdicts = [], []
    for law in fits.get("linear_in_X_db", []):
        vv, z = value_verdict(law["a"]["value"], law["a"]["error"], 0.65, law["chi2_per_dof"])
        poor = law["chi2_per_dof"] > 3
        verdicts.append("inconclusive" if poor and vv == "agree" else vv)
        parts.append(f"W {law['W']:g}: a = {fmt(law['a']['value'], law['a']['error'])} (z = {z:+.1f}, "
                     f"chi²/dof {law['chi2_per_dof']:.2g}{': the points are not on a line, or their errors are understated' if poor else ''})")
    v = combine(verdicts) if verdicts else "pending"
    add(S1, "Q ∝ 1 - 0.65 X_db at every W", "a of Q = Q0 (1 - a X_db) per W against 0.65",
        "; ".join(parts) or "fewer than 3 fractions per W", v + (" (so far)" if v == "agree" and len(verdicts) < 5 else ""))
    v, t = per(lat, "W", "X_db", "R1_mu_bar", None, +1)
    add(S1, "mu_bar in R1 increases with X_db", "slope of <|tau|>/<P> over R1's grid points per W", t, v,
        "unweighted: the slope's error from the scatter about the line")
    for key, name, sign in (("R1_phi", "area fraction in R1", -1), ("R1_Tg", "granular temperature in R1", -1),
                            ("R1_Vx_max", "V_max in R1", -1)):
        v, t = per(lat, "W", "X_db", key, key + "_err" if key != "R1_Vx_max" else None, sign)
        add(S1, f"{name} decreases with X_db", f"slope of {key} per W", t, v,
            "unweighted: the slope's error from the scatter about the line" if key == "R1_Vx_max" else "")
    mix = [r for r in lat if num(r, "X_db") and num(r, "X_db") > 0]
    v, t = per(mix, "W", "X_db", "A_S", "A_S_err", -1)
    add(S1, "order S beside the orifice (A) decreases with X_db", "slope of S_A per W (X_db > 0)", t, v)
    v, t = per(mix, "W", "X_db", "C_S", "C_S_err", +1)
    add(S1, "order S in the bulk (C) increases with X_db", "slope of S_C per W (X_db > 0)", t, v)
    # "almost unaffected": |change over X_db 0.25..1| < 0.1 or not significant
    parts, verdicts = [], []
    for W in sorted({num(r, "W") for r in mix}):
        g = [r for r in mix if num(r, "W") == W]
        s = slope([num(r, "X_db") for r in g], [num(r, "B_S") for r in g], [num(r, "B_S_err") for r in g])
        if s and len(g) >= 3:
            change = abs(s[0]) * 0.75
            verdicts.append("agree" if change < 0.1 or abs(s[0]) < 2 * s[1] else "disagree")
            parts.append(f"W {W:g}: change {change:.2g} over X_db 0.25..1 (slope {fmt(s[0], s[1])})")
    add(S1, "order S in the intermediate region (B) almost unaffected by X_db", "|slope| x 0.75 < 0.1, or not significant",
        "; ".join(parts) or "fewer than 3 fractions", combine(verdicts) if verdicts else "pending")
    parts, verdicts = [], []
    for W in sorted({num(r, "W") for r in lat}):
        g = [r for r in lat if num(r, "W") == W and num(r, "A_z") is not None and num(r, "C_z") is not None]
        for r in g:
            d = num(r, "C_z") - num(r, "A_z")
            e = math.hypot(num(r, "A_z_err") or 0, num(r, "C_z_err") or 0)
            verdicts.append("agree" if d > 2 * e else "disagree" if d < -2 * e else "inconclusive")
        if g:
            parts.append(f"W {W:g}: z_A {fmt(sum(num(r, 'A_z') for r in g) / len(g))}, z_C {fmt(sum(num(r, 'C_z') for r in g) / len(g))}")
    add(S1, "coordination beside the orifice (A) below the bulk's (C)", "z_C - z_A > 2 sigma in every run",
        "; ".join(parts) or "no runs", combine(verdicts) if verdicts else "pending")
    v, t = per(lat, "X_db", "W", "A_z", "A_z_err", -1)
    add(S1, "coordination beside the orifice decreases slightly with W", "slope of z_A against W per X_db", t, v)
    hs = [num(r, "bed_height") for r in lat if num(r, "bed_height")]
    if hs:
        h = sum(hs) / len(hs)
        add(S1, "settled bed about 270 high", "bed_height (top circle) of the runs' beds",
            f"{min(hs):.0f} to {max(hs):.0f} (mean {h:.0f}) over {len(hs)} runs",
            "agree" if abs(h - 270) / 270 < 0.05 else "disagree" if abs(h - 270) / 270 > 0.1 else "inconclusive",
            "within 5 % agrees, beyond 10 % disagrees")
    else:
        add(S1, "settled bed about 270 high", "bed_height", "no runs", "pending")
    ph = [num(r, "bulk_phi") for r in lat if num(r, "bulk_phi")]
    add(S1, "bulk area fraction slightly below random close packing (0.84)", "bulk_phi of the beds (fill::bed_stats)",
        f"{min(ph):.3f} to {max(ph):.3f}" if ph else "no runs",
        ("agree" if all(0.78 < p < 0.84 for p in ph) else "disagree") if ph else "pending",
        "agree when every bed is in (0.78, 0.84)")

    S2 = "two orifices"
    parts, verdicts = [], []
    for X in sorted({num(r, "X_db") for r in two}):
        g = {num(r, "L"): r for r in two if num(r, "X_db") == X}
        if 0 in g and len(g) >= 3:
            q0 = num(g[0], "Q")
            worst = max(num(r, "Q") for L, r in g.items() if L > 0)
            verdicts.append("agree" if worst < q0 else "disagree")
            parts.append(f"X_db {X:g}: Q(0) {fmt(q0)}, largest Q(L>0) {fmt(worst)}")
    add(S2, "Q is largest at L = 0 for every X_db", "Q(0) > Q(L) for every L > 0",
        "; ".join(parts) or "pending runs", combine(verdicts) if verdicts else "pending")
    near = [r for r in two if num(r, "L") is not None and num(r, "L") <= 20]
    v, t = per(near, "X_db", "L", "Q", "Q_err", -1)
    add(S2, "Q decreases with L up to L = 20", "slope of Q against L (L <= 20) per X_db", t, v)
    parts, verdicts = [], []
    for X in sorted({num(r, "X_db") for r in two}):
        g = {num(r, "L"): r for r in two if num(r, "X_db") == X}
        if 20 in g and 40 in g and 0 in g:
            d = num(g[40], "Q") - num(g[20], "Q")
            e = math.hypot(num(g[40], "Q_err"), num(g[20], "Q_err"))
            drop = num(g[0], "Q") - num(g[20], "Q")
            ok = abs(d) < 2 * e or abs(d) < 0.25 * abs(drop)
            verdicts.append("agree" if ok else "disagree")
            parts.append(f"X_db {X:g}: Q(40) - Q(20) = {fmt(d, e)} against Q(0) - Q(20) = {fmt(drop)}")
    add(S2, "Q saturates beyond L = 20", "|Q(40) - Q(20)| < 2 sigma or < a quarter of the drop from L = 0",
        "; ".join(parts) or "pending runs", combine(verdicts) if verdicts else "pending")
    v, t = per(two, "L", "X_db", "Q", "Q_err", -1)
    add(S2, "Q decreases with X_db at every L", "slope dQ/dX_db per L", t, v)
    col = fits.get("two_orifice_collapse")
    if col:
        vb, zb = value_verdict(col["b"]["value"], col["b"]["error"], 0.1, col["chi2_per_dof"])
        vc, zc = value_verdict(col["c"]["value"], col["c"]["error"], 0.1, col["chi2_per_dof"])
        add(S2, "Q/Q0 = exp(-0.1 (1 + X_db) (L/d)^0.1)", "b and c of the collapse fit against 0.1",
            f"b = {fmt(col['b']['value'], col['b']['error'])} (z = {zb:+.1f}), c = {fmt(col['c']['value'], col['c']['error'])} "
            f"(z = {zc:+.1f}), chi²/dof {col['chi2_per_dof']:.2g}", combine([vb, vc]))
    else:
        add(S2, "Q/Q0 = exp(-0.1 (1 + X_db) (L/d)^0.1)", "b, c of the collapse fit", "pending runs", "pending")
    v, t = per(two, "L", "X_db", "R2_phi", "R2_phi_err", -1)
    add(S2, "area fraction in R2 decreases with X_db", "slope of R2_phi per L", t, v)
    v, t = per(two, "L", "X_db", "R2_Tg", "R2_Tg_err", -1)
    add(S2, "granular temperature in R2 decreases with X_db at every L", "slope of R2_Tg per L", t, v)
    for X, sign, word in ((0.0, +1, "increases"), (1.0, -1, "decreases")):
        g = [r for r in two if num(r, "X_db") == X]
        s = slope([num(r, "L") for r in g], [num(r, "R2_Tg") for r in g], [num(r, "R2_Tg_err") for r in g])
        add(S2, f"T_g in R2 {word} with L for X_db = {X:g}", "slope of R2_Tg against L",
            f"{fmt(s[0], s[1])} ({s[2]} runs)" if s else "pending runs", trend_verdict(s, sign) if s and s[2] >= 3 else "pending")
    v, t = per(two, "X_db", "L", "R2_Vy_max", None, -1)
    add(S2, "the largest vertical velocity above the orifice decreases with L", "slope of R2_Vy_max against L per X_db", t,
        v, "unweighted: the slope's error from the scatter about the line")
    parts, verdicts = [], []
    for X in sorted({num(r, "X_db") for r in two}):
        g = [r for r in two if num(r, "X_db") == X and num(r, "R2_phi") is not None]
        if len(g) >= 3:
            span = max(num(r, "R2_phi") for r in g) - min(num(r, "R2_phi") for r in g)
            verdicts.append("agree" if span < 0.05 else "disagree")
            parts.append(f"X_db {X:g}: range {span:.3f}")
    add(S2, "area fraction in R2 varies only slightly with L", "max - min of R2_phi over L per X_db below 0.05",
        "; ".join(parts) or "pending runs", combine(verdicts) if verdicts else "pending")
    parts, verdicts = [], []
    for X in sorted({num(r, "X_db") for r in done}):
        a = [num(r, "R1_phi") for r in lat if num(r, "X_db") == X and num(r, "R1_phi") is not None]
        b = [num(r, "R2_phi") for r in two if num(r, "X_db") == X and num(r, "R2_phi") is not None]
        if a and b:
            d = sum(a) / len(a) - sum(b) / len(b)
            verdicts.append("agree" if d > 0.01 else "disagree" if d < -0.01 else "inconclusive")
            parts.append(f"X_db {X:g}: R1 {sum(a) / len(a):.3f}, R2 {sum(b) / len(b):.3f}")
    add(S2, "area fraction beside the side orifice (R1) above that above a base orifice (R2)", "mean R1_phi - mean R2_phi > 0.01",
        "; ".join(parts) or "pending runs", combine(verdicts) if verdicts else "pending")
    hs = [num(r, "bed_height") for r in two if num(r, "bed_height")]
    add(S2, "settled bed about 400 high", "bed_height of the runs' beds",
        f"{min(hs):.0f} to {max(hs):.0f}" if hs else "pending runs",
        ("agree" if abs(sum(hs) / len(hs) - 400) / 400 < 0.05 else "disagree" if abs(sum(hs) / len(hs) - 400) / 400 > 0.1 else "inconclusive") if hs else "pending")
    return out


def panel(results, r):
    """A run's kept panel fields as {column: [values]}, or None."""
    base = results / r["sweep"] / r["name"]
    for f, opener in ((base / "fields_panel.csv.gz", gzip.open), (base / "fields_panel.csv", open)):
        if f.exists():
            with opener(f, "rt") as fh:
                rd = csv.reader(fh)
                head = next(rd)
                cols = {h: [] for h in head}
                for row in rd:
                    for h, v in zip(head, row):
                        cols[h].append(float(v) if v else math.nan)
                return cols
    return None


def box_mean(F, field, x0, x1, y0, y1):
    v = [f for x, y, f in zip(F["x"], F["y"], F[field]) if x0 <= x <= x1 and y0 <= y <= y1 and math.isfinite(f)]
    return sum(v) / len(v) if v else None


def field_claims(results, rows):
    """The claims the study reads off its field panels (X_db = 0.5), each as a
    comparison of means over boxes of the grid (the boxes are in the test
    column; lengths in d, the origin at the centre of the base)."""
    out = []
    done = [r for r in rows if r["state"] == "complete" and num(r, "X_db") == 0.5]
    lat = sorted((r for r in done if r["silo"] == "lateral"), key=lambda r: num(r, "W"))
    two = sorted((r for r in done if r["silo"] == "base_orifices"), key=lambda r: num(r, "L"))
    S = "side wall, fields"
    F = [(r, panel(results, r)) for r in lat]
    F = [(r, f) for r, f in F if f]

    def each(test, fn, claim, box):
        parts, verdicts = [], []
        for r, f in F:
            ok, txt = fn(r, f)
            if ok is None:
                continue
            verdicts.append("agree" if ok else "disagree")
            parts.append(f"W {num(r, 'W'):g}: {txt}")
        out.append((S, claim, box, "; ".join(parts) or "no panel fields yet", combine(verdicts) if verdicts else "pending", test))

    def dilation(r, f):
        W = num(r, "W")
        a, b = box_mean(f, "phi", 42, 48.5, 3.5, 3.5 + W), box_mean(f, "phi", -20, 0, 60, 100)
        return (None, "") if a is None or b is None else (b - a > 0.02, f"beside {a:.3f}, bulk {b:.3f}")
    each("lower by more than 0.02", dilation, "area fraction lowest beside the orifice (dilation)",
         "phi over x 42..48.5, y 3.5..3.5+W against x -20..0, y 60..100")

    def pressure(r, f):
        W = num(r, "W")
        left, mid, near = (box_mean(f, "pressure", -38.5, -30, 20, 100), box_mean(f, "pressure", -10, 10, 20, 100),
                           box_mean(f, "pressure", 42, 48.5, 3.5, 3.5 + W))
        if None in (left, mid, near):
            return None, ""
        return left > mid > near, f"left {left:.3g}, middle {mid:.3g}, beside {near:.3g}"
    each("left > middle > beside", pressure, "pressure highest toward the left wall, least beside the orifice",
         "P over x -38.5..-30 / -10..10 (y 20..100) / x 42..48.5, y 3.5..3.5+W")

    def shear(r, f):
        W = num(r, "W")
        left, near = box_mean(f, "shear_stress", -38.5, -30, 20, 100), box_mean(f, "shear_stress", 42, 48.5, 3.5, 3.5 + W)
        mx = max((v for v in f["shear_stress"] if math.isfinite(v)), default=None)
        if None in (left, near, mx):
            return None, ""
        xs = [x for x, v in zip(f["x"], f["shear_stress"]) if v == mx]
        return left > near and xs[0] < 0, f"left {left:.3g}, beside {near:.3g}, maximum at x = {xs[0]:g}"
    each("left > beside, and the grid's maximum in the left half", shear,
         "shear stress largest near the left wall, least beside the orifice", "|tau| over the same boxes")

    def stagnant(r, f):
        corner, top = box_mean(f, "speed", -38.5, -25, 1.5, 15), max((v for v in f["speed"] if math.isfinite(v)), default=None)
        return (None, "") if corner is None or not top else (corner < 0.05 * top, f"corner {corner:.3g}, fastest {top:.3g}")
    each("mean |V| in the corner below 5 % of the fastest point", stagnant,
         "a stagnant zone at the left of the base", "|V| over x -38.5..-25, y 1.5..15")

    def omega(r, f):
        W = num(r, "W")
        pts = sorted(((abs(v), x, y) for x, y, v in zip(f["x"], f["y"], f["omega"]) if math.isfinite(v)), reverse=True)[:10]
        if not pts:
            return None, ""
        near = sum(1 for _, x, y in pts if x > 42 and (abs(y - 3.5) < 5 or abs(y - 3.5 - W) < 5))
        return near >= 5, f"{near} of the 10 largest |Omega| within 5 of an orifice edge"
    each("at least 5 of the 10 largest |Omega| within 5 d of an edge", omega,
         "rotation largest at the orifice's two edges", "the grid points of largest |Omega|")

    S = "two orifices, fields"
    F2 = [(r, panel(results, r)) for r in two]
    F2 = [(r, f) for r, f in F2 if f]
    for field, word, claim, sign in (("speed", "speed in the bulk", "the bulk's velocity decreases with L", -1),
                                     ("shear_stress", "|tau| between the orifices", "shear stress between the orifices grows with L", +1),
                                     ("pressure", "P between the orifices", "pressure between the orifices grows with L", +1)):
        box = (-20, 20, 80, 140) if field == "speed" else (-5, 5, 1.5, 15)
        xs, ys = [], []
        for r, f in F2:
            v = box_mean(f, field, *box)
            if v is not None:
                xs.append(num(r, "L"))
                ys.append(v)
        s = slope(xs, ys, [1e-9] * len(xs)) if len(xs) >= 3 else None
        out.append((S, claim, f"slope of the mean {word} (x {box[0]}..{box[1]}, y {box[2]}..{box[3]}) against L, X_db 0.5",
                    ", ".join(f"L {x:g}: {y:.3g}" for x, y in zip(xs, ys)) + (f"; slope {fmt(s[0], s[1])}" if s else "") or "no panel fields yet",
                    trend_verdict(s, sign) if s else "pending", "unweighted: the slope's error from the scatter"))
    return out


def table(rows, fits, results=None):
    lines = ["| # | silo | the study says | our test | our numbers | verdict | note |", "|---|---|---|---|---|---|---|"]
    extra = field_claims(results, rows) if results is not None else []
    for k, (section, claim, test, ours, verdict, why) in enumerate(claims(rows, fits) + extra, 1):
        lines.append(f"| {k} | {section} | {claim} | {test} | {ours} | **{verdict}** | {why} |")
    states = {}
    for r in rows:
        states[r["state"]] = states.get(r["state"], 0) + 1
    lines.append("")
    lines.append("Runs: " + ", ".join(f"{n} {s}" for s, n in sorted(states.items())) + ".")
    return "\n".join(lines)


def runs_table(rows):
    """One line per run: its state, Q with its block error, the drift and trend
    tests, where the flow is steady from, the discharge's wall time."""
    lines = ["| run | state | Q ± block error | halves differ (sigmas) | trend t | steady from | bed height | discharge wall time | body-steps/s |",
             "|---|---|---|---|---|---|---|---|---|"]
    total = 0.0
    for r in rows:
        w = num(r, "discharge_wall_s")
        total += w or 0
        q = fmt(num(r, "Q"), num(r, "Q_err"), 4) if num(r, "Q") is not None else "–"
        drift = num(r, "drift_sig")
        lines.append(f"| {r['name']} | {r['state']}{' (' + r['note'] + ')' if r['note'] else ''} | {q} | "
                     f"{'–' if drift is None else f'{drift:+.1f}'}{' drift' if r.get('drift') == '1' else ''} | "
                     f"{fmt(num(r, 'trend_t'), None, 2)}{' trend' if r.get('trend') == '1' else ''} | "
                     f"{fmt(num(r, 'steady_from'))} | {fmt(num(r, 'bed_height'))} | "
                     f"{'–' if w is None else f'{w / 60:.1f} min'} | {fmt(num(r, 'body_steps_per_s'), None, 3)} |")
    lines.append("")
    lines.append(f"Discharge wall time of the runs above: {total / 3600:.2f} h of one core each.")
    return "\n".join(lines)


def replace_block(text, name, body, doc):
    new, n = re.subn(rf"(<!-- {name}:begin -->\n)(?:.*?\n)?(<!-- {name}:end -->)",
                     lambda m: m.group(1) + body + "\n" + m.group(2), text, flags=re.S)
    if n != 1:
        sys.exit(f"claims: {doc} has no <!-- {name}:begin --> ... <!-- {name}:end --> block")
    return new


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    res = pathlib.Path(sys.argv[1])
    if not (res / "results.csv").exists():
        sys.exit(f"claims: {res} has no results.csv (run grainflow collect first)")
    rows, fits = load(res)
    t = table(rows, fits, res)
    if len(sys.argv) >= 4 and sys.argv[2] == "--update":
        doc = pathlib.Path(sys.argv[3])
        text = replace_block(doc.read_text(), "claims", t, doc)
        text = replace_block(text, "runs", runs_table(rows), doc)
        doc.write_text(text)
    else:
        print(t)
        print()
        print(runs_table(rows))


if __name__ == "__main__":
    main()
