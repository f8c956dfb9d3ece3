#!/usr/bin/env python3
"""Test of scripts/plot_study.py on a results folder whose contents are known.

The fixture is written here, in the layout of `grainflow collect`
(apps/collect.hpp): results.csv, fits.json and RESULTS/<sweep>/<point>/
with summary.json (walls, the R1 profile) and fields_panel.csv (one of
them gzipped) for the X_db = 0.5 runs. Two sweeps:

  fixture_lateral       W/d = 25, 30, 35 x X_db = 0, 0.5, 1, with
                        Q = 0.4 (1 - 0.65 X_db) (W/d)^(1.5 + X_db/2): the
                        study's laws exactly; W 30 X_db 1 failed, W 35 X_db 1
                        missing, W 35 X_db 0.5 incomplete
  fixture_two           L/d = 0, 5, 20, 40 x X_db = 0, 0.5, W/d = 20, with
                        Q = 300 exp(-0.1 (1 + X_db) (L/d)^0.1); L 40 X_db 0.5
                        missing, L 5 X_db 0 foreign

Checks:
  1. plot_study.py exits 0 and writes the 24 figures; each PNG is read back
     and shows data (pixel statistics, as tests/scripts/check_figures.py).
  2. Its output names every row that is not a result, with its state.
  3. Its numbers, through its own functions on the fixture: Q/Q_0, the
     profile's y/W, the fields read back from CSV and gzipped CSV, the V_y
     row at y = 3, the base's orifices from the walls.
  4. A folder whose rows are all missing: exit 0, every figure skipped with
     a note, no PNG; a folder without results.csv: exit 1 naming it.

Usage: check_plot_study.py PYTHON SCRIPT OUT_DIR
"""
import csv
import gzip
import importlib.util
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg
import numpy as np

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


# ---- the fixture ----------------------------------------------------------------------

COLUMNS = ["sweep", "name", "state", "note", "silo", "W", "L", "X_db", "Q", "Q_err"]
for reg in ("R1", "R2", "A", "B", "C"):
    COLUMNS += [reg + s for s in ("_phi", "_phi_err", "_Tg", "_Tg_err", "_z", "_z_err", "_Vx_max", "_Vy_max",
                                  "_mu_bar", "_S", "_S_err")]
LAT_HALF, LAT_BOTTOM, LAT_TOP = 50.0, 3.5, 300.0
TWO_HALF, TWO_W, TWO_TOP = 75.0, 20.0, 400.0


def q_lateral(W, X):
    return 0.4 * (1 - 0.65 * X) * W ** (1.5 + X / 2)


def q_two(L, X):
    return 300.0 * math.exp(-0.1 * (1 + X) * L ** 0.1)


def lateral_walls(W):
    b = LAT_BOTTOM
    return [[-LAT_HALF, 0, LAT_HALF, 0], [-LAT_HALF, 0, -LAT_HALF, LAT_TOP], [LAT_HALF, 0, LAT_HALF, b],
            [LAT_HALF, b + W, LAT_HALF, LAT_TOP]]


def two_walls(L):
    w = [[-TWO_HALF, 0, -TWO_HALF, TWO_TOP], [TWO_HALF, 0, TWO_HALF, TWO_TOP], [-TWO_HALF, 0, -L / 2 - TWO_W, 0],
         [L / 2 + TWO_W, 0, TWO_HALF, 0]]
    if L > 0:
        w.append([-L / 2, 0, L / 2, 0])
    return w


def lateral_field(x, y, W):
    """Smooth fields that vary over the grid (a flow towards the orifice at x = 50)."""
    r2 = (x - LAT_HALF) ** 2 + (y - LAT_BOTTOM - W / 2) ** 2
    g = np.exp(-r2 / (2 * W * W))
    return {"phi": 0.82 - 0.25 * g, "omega": 0.3 * g * np.sin(y / 7.0) + 0.1 * np.cos(x / 13.0), "omega_fluct": 0.01 + 0.2 * g,
            "speed": 0.05 + 2.0 * g, "velocity_x": 1.5 * g, "velocity_y": -1.2 * g,
            "granular_temperature": 1e-4 + 0.5 * g, "pressure": 0.8 * (150 - y) + 20 * np.cos(x / 9.0),
            "shear_stress": 5 + 10 * np.abs(np.sin(x / 15.0)) * (1 - g)}


def two_field(x, y, L):
    """V_y linear in y (so that the mean of the rows y = 2.5 and 3.5 is V_y at
    y = 3), peaked over the orifices; the other fields vary in x and y."""
    xc = L / 2 + TWO_W / 2
    g = np.exp(-((x - xc) ** 2) / 288.0) + np.exp(-((x + xc) ** 2) / 288.0)
    h = y / 80.0
    return {"phi": 0.8 - 0.2 * g * np.exp(-y / 20) - 0.1 * h, "omega": 0.2 * g * np.sign(x) + 0.1 * np.cos(x / 13.0),
            "omega_fluct": 0.01 + 0.1 * g + 0.05 * h, "speed": 0.02 + 1.5 * g + 0.3 * h,
            "velocity_x": -0.1 * g * np.sign(x), "velocity_y": -(1 + 0.1 * y) * g,
            "granular_temperature": 1e-4 + 0.3 * g + 0.1 * h, "pressure": 0.8 * (150 - y) + 5 * np.cos(x / 11.0),
            "shear_stress": 3 + 8 * np.abs(np.sin(x / 20.0)) + 2 * h}


PANEL_COLUMNS = ["x", "y", "phi", "omega", "omega_fluct", "speed", "velocity_x", "velocity_y",
                 "granular_temperature", "pressure", "shear_stress"]


def write_panel(path, xs, ys, fields_of, gz):
    X, Y = np.meshgrid(xs, ys)  # rows y, x fastest: collect's order
    F = fields_of(X, Y)
    lines = [",".join(PANEL_COLUMNS)]
    for j in range(len(ys)):
        for i in range(len(xs)):
            lines.append(",".join(repr(float(v)) for v in [xs[i], ys[j]] + [F[c][j, i] for c in PANEL_COLUMNS[2:]]))
    text = "\n".join(lines) + "\n"
    if gz:
        with gzip.open(str(path) + ".gz", "wt") as f:
            f.write(text)
    else:
        path.write_text(text)


LAT_X = np.arange(-38.5, 49.0, 2.0)
LAT_Y = np.arange(1.5, 100.0, 2.0)
TWO_X = np.arange(-68.5, 69.0, 1.0)
TWO_Y = np.arange(1.5, 81.0, 1.0)


def profile_bins(W, X):
    """R1's profile: 10 bins over y = 2..W+5 with known normalised velocities."""
    bins = []
    for k in range(10):
        lo = 2.0 + k * (W + 3) / 10
        hi = lo + (W + 3) / 10
        c = (lo + hi) / 2
        u = math.sin(math.pi * (c - 2) / (W + 3))
        bins.append({"lo": lo, "hi": hi, "centre": c, "normalised": c / 1.0, "vx_normalised": u * (1 - 0.2 * X),
                     "vy_normalised": -u, "vx": {"value": u}, "vy": {"value": -u}})
    return bins


def fixture(root):
    """Writes the fixture RESULTS folder; returns its rows as dicts."""
    rows = []
    for W in (25.0, 30.0, 35.0):
        for X in (0.0, 0.5, 1.0):
            name = "lateral_W%g_xdb%.2f" % (W, X)
            state, note = "complete", ""
            if (W, X) == (30.0, 1.0):
                state, note = "failed", "exit status 1 (sweep/logs/%s.log)" % name
            elif (W, X) == (35.0, 1.0):
                state = "missing"
            elif (W, X) == (35.0, 0.5):
                state, note = "incomplete", "stopped at t = 50"
            r = {"sweep": "fixture_lateral", "name": name, "state": state, "note": note, "silo": "lateral",
                 "W": W, "X_db": X}
            if state == "complete":
                Q = q_lateral(W, X)
                r.update({"Q": Q, "Q_err": 0.02 * Q, "R1_phi": 0.75 - 0.05 * X + 0.001 * W, "R1_phi_err": 0.002,
                          "R1_Tg": 3.0 - 1.5 * X + 0.02 * W, "R1_Tg_err": 0.05, "R1_mu_bar": 0.5 + 0.2 * X,
                          "R1_Vx_max": 2.0 - 0.5 * X + 0.01 * W, "R1_Vy_max": 1.5 - 0.4 * X + 0.01 * W})
                for k, reg in enumerate(("A", "B", "C")):
                    r[reg + "_z"] = 2.5 + 0.3 * k + 0.01 * W - 0.1 * X
                    r[reg + "_z_err"] = 0.02
                    if X > 0:  # S has no dumbbells to measure at X_db = 0
                        r[reg + "_S"] = (0.3 - 0.2 * X, 0.1, 0.1 + 0.2 * X)[k]
                        r[reg + "_S_err"] = 0.02
            rows.append(r)
    for L in (0.0, 5.0, 20.0, 40.0):
        for X in (0.0, 0.5):
            name = "two_L%g_xdb%.2f" % (L, X)
            state, note = "complete", ""
            if (L, X) == (40.0, 0.5):
                state = "missing"
            elif (L, X) == (5.0, 0.0):
                state, note = "foreign", "run by grainflow 0000000, the others by 1111111"
            r = {"sweep": "fixture_two", "name": name, "state": state, "note": note, "silo": "base_orifices",
                 "W": TWO_W, "L": L, "X_db": X}
            if state == "complete":
                Q = q_two(L, X)
                r.update({"Q": Q, "Q_err": 0.02 * Q, "R2_phi": 0.7 - 0.05 * X, "R2_phi_err": 0.003,
                          "R2_Tg": 2.0 - X + 0.01 * L, "R2_Tg_err": 0.04})
            rows.append(r)
    root.mkdir(parents=True)
    with open(root / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(["%.17g" % r[c] if isinstance(r.get(c), float) else r.get(c, "") for c in COLUMNS])
    gz_done = False
    for r in rows:
        if r["state"] in ("missing",):
            continue
        d = root / r["sweep"] / r["name"]
        d.mkdir(parents=True)
        lat = r["silo"] == "lateral"
        s = {"complete": r["state"] == "complete",
             "walls": lateral_walls(r["W"]) if lat else two_walls(r["L"]),
             "observers": {"region_stats": {"regions": [
                 {"name": "R1", "profile": {"axis": "y", "origin": 0.0, "scale": 1.0,
                                            "bins": profile_bins(r["W"], r["X_db"])}}] if lat else []}}}
        (d / "summary.json").write_text(json.dumps(s))
        if r["state"] == "complete" and r["X_db"] == 0.5:
            if lat:
                write_panel(d / "fields_panel.csv", LAT_X, LAT_Y, lambda x, y: lateral_field(x, y, r["W"]), gz=not gz_done)
                gz_done = True
            else:
                write_panel(d / "fields_panel.csv", TWO_X, TWO_Y, lambda x, y: two_field(x, y, r["L"]), gz=False)
    fits = {
        "power_law_in_W": [{"X_db": X, "n": {"value": 1.5 + X / 2, "error": 0.05},
                            "C": {"value": 0.4 * (1 - 0.65 * X), "error": 0.01}, "n_study": 1.5 + X / 2}
                           for X in (0.0, 0.5)],
        "beverloo_discs": {"k": {"value": 1.0, "error": 0.3}, "C": {"value": 0.42, "error": 0.02}},
        "linear_in_X_db": [{"W": W, "a": {"value": 0.65, "error": 0.02}, "Q0": {"value": q_lateral(W, 0), "error": 1}}
                           for W in (25.0, 30.0)],
        "two_orifice_collapse": {"b": {"value": 0.1, "error": 0.01}, "c": {"value": 0.1, "error": 0.02}},
        "runs": {"complete": 20, "failed": 1, "missing": 2, "incomplete": 1, "foreign": 1},
    }
    (root / "fits.json").write_text(json.dumps(fits))
    return rows


# ---- reading the figures back ------------------------------------------------------------


def coloured(rgb):
    # as check_figures.py: white, black, grey text and lines are not coloured;
    # every colour of viridis, plasma, RdBu and tab10 is
    return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 0.15


def frequent_colours(rgb, mask, least):
    """Colours (16 levels a channel) of at least `least` interior pixels (as check_figures.py)."""
    q = np.round(rgb * 15).astype(int)
    codes = q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]
    inner = mask.copy()
    inner[1:-1, 1:-1] &= ((codes[1:-1, 1:-1] == codes[:-2, 1:-1]) & (codes[1:-1, 1:-1] == codes[2:, 1:-1])
                          & (codes[1:-1, 1:-1] == codes[1:-1, :-2]) & (codes[1:-1, 1:-1] == codes[1:-1, 2:]))
    inner[0, :] = inner[-1, :] = inner[:, 0] = inner[:, -1] = False
    _, counts = np.unique(codes[inner], return_counts=True)
    return int((counts >= least).sum())


def load(path):
    check(path.exists(), "%s exists" % path.name)
    if not path.exists():
        return None
    # a figure with axes, text and data is tens of kB; an empty or truncated one is not
    check(path.stat().st_size > 5000, "%s is %d bytes (> 5000)" % (path.name, path.stat().st_size))
    img = mpimg.imread(str(path))
    check(img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, "%s is %s pixels" % (path.name, img.shape))
    return img[..., :3].astype(float)


# (figure, the number of data series it draws in distinct colours: order_abc
# has W 25 and 30 only, S being undefined at X_db = 0 and W 35's X_db 0.5 and
# 1 not complete)
LINE_FIGURES = [("q_vs_xdb.png", 3), ("q_scaling_lateral.png", 3), ("r1_vs_xdb.png", 3), ("profiles_r1.png", 3),
                ("vmax_r1.png", 3), ("order_abc.png", 2), ("coordination_abc.png", 3), ("q_two_orifices.png", 2),
                ("r2_vs_l.png", 2), ("vy_above_base.png", 3)]
FIELDS = ["phi", "Omega", "Omega_fl", "V", "Tg", "P", "tau"]


def check_figures(fig):
    for name, series in LINE_FIGURES:
        img = load(fig / name)
        if img is None:
            continue
        c = coloured(img)
        # the data: `series` lines of markers and 1.3-pixel lines across axes
        # 400 to 600 pixels wide, each at least ~500 coloured pixels (three
        # points give two segments across the axes), over one to four panels;
        # the legend's samples alone are ~30 pixels a series. A figure drawn
        # without data (every row dropped) has only the legend or nothing.
        check(c.sum() > 500 * series, "%s: %d coloured pixels (> %d: %d series of ~500)"
              % (name, c.sum(), 500 * series, series))
        # one colour a series (viridis spread over the groups, a marker of
        # ~45 pixels a point): at least `series` colours of >= 20 interior
        # pixels; all series in one colour (the groups not told apart) gives 1
        k = frequent_colours(img, c, 20)
        check(k >= series, "%s: %d distinct data colours (>= %d series)" % (name, k, series))
    for silo in ("lateral", "two_orifices"):
        for f in FIELDS:
            name = "fields_%s_%s.png" % (silo, f)
            img = load(fig / name)
            if img is None:
                continue
            # the colorbar (a full gradient) lies in the right ~12 %: leave it out
            left = img[:, : int(0.85 * img.shape[1])]
            c = coloured(left)
            # the maps: two or three complete columns of three (the
            # incomplete or missing one is an empty axis with a note), each a
            # grid filling its axes (44 x 50 or 138 x 80 cells) above a
            # suptitle: 0.17 to 0.32 of the image measured; below 0.1 the
            # maps are missing or all masked
            check(c.mean() > 0.1, "%s: coloured pixels %.3f of the image (> 0.1)" % (name, c.mean()))
            # the fixture's fields vary smoothly over each map: tens of
            # colours of ~10 x 10-pixel cells; a constant field (a wrong
            # column, all NaN) gives 1 or 2
            k = frequent_colours(left, c, 30)
            check(k >= 8, "%s: %d distinct colours (>= 8)" % (name, k))


# ---- the script's own numbers -----------------------------------------------------------------


def load_module(script):
    spec = importlib.util.spec_from_file_location("plot_study", script)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def check_numbers(ps, root, rows):
    results = ps.read_results(str(root / "results.csv"))
    check(len(results) == len(rows), "read_results: %d rows (%d written)" % (len(results), len(rows)))
    # Q/Q_0: results.csv holds Q to 17 digits, so the ratio is the model's
    # exp(-0.1 (1 + X_db) (L/d)^0.1) to a few ulps (tolerance 1e-12 relative);
    # its error the two 2 % errors in quadrature, 0.02 sqrt(2) Q/Q_0 (L > 0)
    gaps = ps.Gaps()
    two = [r for r in results if r.silo == "base_orifices"]
    data = ps.q_over_q0(two, gaps)
    worst = werr = 0.0
    n = 0
    for X, pts in data.items():
        for L, ratio, err, _ in pts:
            want = q_two(L, X) / q_two(0, X)
            worst = max(worst, abs(ratio / want - 1))
            if L > 0:
                werr = max(werr, abs(err / (0.02 * math.sqrt(2) * ratio) - 1))
            n += 1
    # 4 + 3 complete points less the foreign L = 5, X_db = 0
    check(n == 6, "q_over_q0: %d points (6: the complete rows with a complete L = 0 at their X_db)" % n)
    check(worst < 1e-12, "q_over_q0: Q/Q_0 within %.1e of exp(-0.1 (1 + X_db) (L/d)^0.1) (< 1e-12)" % worst)
    check(werr < 1e-12, "q_over_q0: its error within %.1e of 0.02 sqrt(2) Q/Q_0 (< 1e-12)" % werr)
    why = dict(gaps.items)
    check("missing" in why and "L=40 X_db=0.5" in why["missing"], "q_over_q0: the missing L=40 X_db=0.5 is listed")
    # the profile's y/W: the bin centre over W (the fixture's own "normalised"
    # uses scale 1, as the tiny sweeps' scenes, and must not be used); exact
    # but for one division (1e-12)
    s = json.loads((root / "fixture_lateral" / "lateral_W30_xdb0.50" / "summary.json").read_text())
    p = ps.region_profile(s, "R1", 30.0)
    want = [b["centre"] / 30.0 for b in profile_bins(30.0, 0.5)]
    check(p is not None and len(p) == 10 and max(abs(a[0] - b) for a, b in zip(p, want)) < 1e-12,
          "region_profile: y/W = centre / W for the 10 bins (to 1e-12)")
    # the fields read back, gzipped and plain: the fixture writes every value
    # with repr(), so each grid point holds its field exactly (1e-12 relative
    # allows for nothing but the print round-trip); a transposed or shifted
    # grid is off by O(1)
    for name, xs, ys, f in (("lateral_W25_xdb0.50", LAT_X, LAT_Y, lambda x, y: lateral_field(x, y, 25.0)),
                            ("two_L20_xdb0.50", TWO_X, TWO_Y, lambda x, y: two_field(x, y, 20.0))):
        sweep = "fixture_lateral" if name.startswith("lateral") else "fixture_two"
        d = root / sweep / name
        got = ps.read_panel(str(d))
        gz = (d / "fields_panel.csv.gz").exists()
        if got is None:
            check(False, "read_panel: %s read (%s)" % (name, "gzipped" if gz else "plain"))
            continue
        gx, gy, F = got
        X, Y = np.meshgrid(xs, ys)
        ref = f(X, Y)
        err = max(float(np.max(np.abs(F[c] - ref[c]) / np.maximum(np.abs(ref[c]), 1e-300))) for c in ref)
        check(np.array_equal(gx, xs) and np.array_equal(gy, ys) and err < 1e-12,
              "read_panel: %s (%s) %d x %d grid, fields within %.1e relative (< 1e-12)"
              % (name, "gzipped" if gz else "plain", len(gx), len(gy), err))
        if sweep == "fixture_two":
            # V_y is linear in y: the mean of the rows 2.5 and 3.5 is V_y at y = 3 (1e-12 absolute: values of order 1)
            vy, at = ps.row_profile(gy, F["velocity_y"], ps.VY_ROW_Y)
            want = two_field(xs, np.full_like(xs, 3.0), 20.0)["velocity_y"]
            check(list(at) == [2.5, 3.5] and float(np.max(np.abs(vy - want))) < 1e-12,
                  "row_profile: rows %s averaged, V_y(x, 3) within %.1e (< 1e-12)"
                  % (list(at), float(np.max(np.abs(vy - want)))))
    # the orifices from the walls: [-L/2 - W, -L/2] and [L/2, L/2 + W] exactly
    for L in (0.0, 20.0):
        g = ps.base_gaps(two_walls(L))
        want = [(-L / 2 - TWO_W, -L / 2), (L / 2, L / 2 + TWO_W)] if L > 0 else [(-TWO_W, TWO_W)]
        check(len(g) == len(want) and all(abs(a - c) < 1e-12 and abs(b - e) < 1e-12 for (a, b), (c, e) in zip(g, want)),
              "base_gaps: L = %g gives the orifices %s (got %s)" % (L, want, g))


def main():
    python, script, out = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    shutil.rmtree(out, ignore_errors=True)
    root = out / "results"
    rows = fixture(root)
    p = subprocess.run([python, script, str(root)], capture_output=True, text=True)
    log = p.stdout + p.stderr
    print(log)
    check(p.returncode == 0, "plot_study.py exit status %d (0)" % p.returncode)
    check("Traceback" not in log, "no traceback")
    check_figures(root / "figures")
    pngs = sorted(x.name for x in (root / "figures").glob("*.png"))
    check(len(pngs) == len(LINE_FIGURES) + 2 * len(FIELDS), "%d PNGs written (%d)" % (len(pngs), len(LINE_FIGURES) + 2 * len(FIELDS)))
    # every row that is not a result is named with its state, in the
    # summary and in a figure's note
    for r in rows:
        if r["state"] != "complete":
            line = "not a result: %s/%s (%s" % (r["sweep"], r["name"], r["state"])
            check(line in p.stdout, "output names %s/%s as %s" % (r["sweep"], r["name"], r["state"]))
    check("q_vs_xdb.png: not shown:" in p.stdout and "missing (1): W=35 X_db=1" in p.stdout
          and "failed: exit status 1" in p.stdout,
          "q_vs_xdb.png's note lists the missing W=35 X_db=1 and the failed W=30 X_db=1")
    check("fields_lateral_phi.png: not shown: incomplete: stopped at t = 50 (1): W=35 X_db=0.5" in p.stdout,
          "the lateral field panels name the incomplete W=35 X_db=0.5")
    # order_abc: S is empty at X_db = 0 (no dumbbells): left out by
    # definition (its title says so), not listed as lacking a value
    order = [l for l in p.stdout.splitlines() if l.startswith("plot_study.py: order_abc.png: not shown:")]
    check(len(order) == 1 and "W=35 X_db=1" in order[0] and "X_db=0;" not in order[0] and "X_db=0," not in order[0]
          and "no A_S" not in order[0], "order_abc.png's note lists W=35 X_db=1 and no X_db = 0 row")

    check_numbers(load_module(script), root, rows)

    # every row missing: nothing to draw, every figure skipped with a note, exit 0
    empty = out / "all_missing"
    empty.mkdir()
    with open(empty / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r["sweep"], r["name"], "missing", "", r["silo"], r["W"], r.get("L", ""), r["X_db"]]
                       + [""] * (len(COLUMNS) - 8))
    p = subprocess.run([python, script, str(empty)], capture_output=True, text=True)
    print(p.stdout + p.stderr)
    skipped = p.stdout.count("plot_study.py: skip ")
    pngs = list((empty / "figures").glob("*.png"))
    # 12 skip notes: the 10 line figures and one per silo for the field panels
    check(p.returncode == 0 and skipped == 12 and not pngs,
          "all missing: exit %d (0), %d skip notes (12), %d PNGs (0)" % (p.returncode, skipped, len(pngs)))
    check("no fits.json" in p.stdout, "all missing: says it has no fits.json")

    none = out / "no_results"
    none.mkdir()
    p = subprocess.run([python, script, str(none)], capture_output=True, text=True)
    check(p.returncode == 1 and "results.csv does not exist" in p.stderr,
          "no results.csv: exit %d (1) and a message naming it" % p.returncode)

    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    print("all plot_study checks passed")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.stderr.write("usage: check_plot_study.py PYTHON SCRIPT OUT_DIR\n")
        sys.exit(2)
    sys.exit(main())
