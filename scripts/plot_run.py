#!/usr/bin/env python3
"""Figures of a grainflow run folder (docs/outputs.md).

    python3 scripts/plot_run.py RUN_DIR [--out DIR] [--dpi N]

Reads what the run folder holds and writes PNGs to RUN_DIR/figures/ (or --out):

  snapshot.png        the last dump (dumps/dump.<step>.lammpstrj): every circle
                      to scale, coloured by its body's speed, with the open
                      silo's walls from summary.json's "walls" ([x0, y0, x1, y1]
                      a segment, apps/run.hpp), else from scene.json's geometry
                      (said so), and the orifices (the walls' gaps) in red
  discharge.png       discharged mass against time (discharge.csv, else the
                      discharged mass of timeseries.csv), with the fitted line of
                      summary.json's Q over its fit window
  timeseries.png      every column of timeseries.csv against time
  field_<name>.png    the maps of fields.csv: area fraction, velocity (speed with
                      arrows), pressure, shear stress, granular temperature

An input that is absent is skipped with a note on stdout; an input that is
present but unreadable is an error. Exit status: 0 when every figure whose
input exists was written, 1 on any error (a missing or empty RUN_DIR, a
malformed file), 2 on bad arguments. Needs Debian's python3-matplotlib (and
its numpy).
"""

import argparse
import csv
import glob
import json
import math
import os
import re
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.colors import LogNorm
    import numpy as np
except ImportError as e:  # pragma: no cover - depends on the machine
    # Debian's python3-matplotlib serves Debian's /usr/bin/python3 only: a
    # python3 first on PATH (pyenv, a venv) lacks it. Try that one once.
    debian = "/usr/bin/python3"
    if (os.path.exists(debian) and os.path.realpath(sys.executable) != os.path.realpath(debian)
            and not os.environ.get("GRAINFLOW_PLOT_REEXEC")):
        os.environ["GRAINFLOW_PLOT_REEXEC"] = "1"
        os.execv(debian, [debian] + sys.argv)
    sys.stderr.write("plot_run.py: error: cannot import matplotlib/numpy (%s) with %s; install Debian's "
                     "python3-matplotlib (apt-get install python3-matplotlib) and run with /usr/bin/python3\n"
                     % (e, sys.executable))
    sys.exit(1)


class RunError(Exception):
    """A problem with the run folder's files (reported, exit status 1)."""


def note(msg):
    print("plot_run.py: " + msg)
    sys.stdout.flush()


# ---- reading ------------------------------------------------------------------------


def read_json(path):
    """The parsed JSON file, or None if absent; malformed JSON is a RunError."""
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise RunError("%s: not readable JSON: %s" % (path, e))


def read_csv(path):
    """(header, rows) of a CSV file of numbers and words; None if absent."""
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise RunError("%s: empty file (not even a header)" % path)
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r]
    for k, r in enumerate(body):
        if len(r) != len(header):
            raise RunError("%s: line %d has %d cells, the header %d" % (path, k + 2, len(r), len(header)))
    return header, body


def strip_unit(name):
    """'phi [1]' -> 'phi'."""
    return re.sub(r"\s*\[.*\]\s*$", "", name).strip()


def unit_of(name):
    m = re.search(r"\[(.*)\]\s*$", name)
    return m.group(1) if m else ""


def numeric_column(path, header, rows, names):
    """The first column whose name (units stripped, case-insensitive) is one of
    `names`, as floats; None when there is none."""
    plain = [strip_unit(h).lower() for h in header]
    for n in names:
        if n.lower() in plain:
            k = plain.index(n.lower())
            try:
                # an empty cell is a value not defined yet (e.g. the running Q
                # before the fit window opens): NaN, drawn as a gap
                return np.array([float(r[k]) if r[k].strip() != "" else np.nan for r in rows], dtype=float)
            except ValueError as e:
                raise RunError("%s: column '%s' is not numeric: %s" % (path, header[k], e))
    return None


def dump_step(path):
    m = re.search(r"dump\.(\d+)\.lammpstrj$", path)
    return int(m.group(1)) if m else -1


def read_dump(path):
    """The last frame of a LAMMPS text dump: (timestep, box 3x2, {column: array})."""
    with open(path) as f:
        lines = f.read().splitlines()
    frame, i = None, 0
    while i < len(lines):
        if lines[i].strip() != "ITEM: TIMESTEP":
            raise RunError("%s: line %d: expected 'ITEM: TIMESTEP', got '%s'" % (path, i + 1, lines[i]))
        try:
            step = int(lines[i + 1])
            if lines[i + 2].strip() != "ITEM: NUMBER OF ATOMS":
                raise ValueError("no 'ITEM: NUMBER OF ATOMS' on line %d" % (i + 3))
            n = int(lines[i + 3])
            if not lines[i + 4].startswith("ITEM: BOX BOUNDS"):
                raise ValueError("no 'ITEM: BOX BOUNDS' on line %d" % (i + 5))
            box = np.array([[float(v) for v in lines[i + 5 + d].split()[:2]] for d in range(3)])
            if not lines[i + 8].startswith("ITEM: ATOMS"):
                raise ValueError("no 'ITEM: ATOMS' on line %d" % (i + 9))
            cols = lines[i + 8].split()[2:]
            rows = [lines[i + 9 + k].split() for k in range(n)]
            data = np.array(rows, dtype=float).reshape(n, len(cols))
        except (ValueError, IndexError) as e:
            raise RunError("%s: not a LAMMPS text dump frame at line %d: %s" % (path, i + 1, e))
        frame = (step, box, {c: data[:, k] for k, c in enumerate(cols)})
        i += 9 + n
    if frame is None:
        raise RunError("%s: empty dump file" % path)
    for c in ("x", "y", "radius"):
        if c not in frame[2]:
            raise RunError("%s: the ATOMS line has no '%s' column (columns: %s)" % (path, c, " ".join(frame[2])))
    return frame


def wall_segments(v):
    """[(x0, y0, x1, y1)] of a list of [x0, y0, x1, y1, ...] lists or
    {"x0", "y0", "x1", "y1"} objects; None if v is not such a list."""
    if not isinstance(v, list) or not v:
        return None
    out = []
    for s in v:
        if isinstance(s, list) and len(s) >= 4 and all(isinstance(t, (int, float)) for t in s[:4]):
            out.append(tuple(float(t) for t in s[:4]))
        elif isinstance(s, dict) and all(isinstance(s.get(k), (int, float)) for k in ("x0", "y0", "x1", "y1")):
            out.append(tuple(float(s[k]) for k in ("x0", "y0", "x1", "y1")))
        else:
            return None
    return out


def summary_walls(summary):
    """The walls summary.json lists: "walls", one [x0, y0, x1, y1] per segment
    of the open silo, as apps/run.hpp writes them (or under "silo")."""
    if not isinstance(summary, dict):
        return None
    w = wall_segments(summary.get("walls"))
    if w is None and isinstance(summary.get("silo"), dict):
        w = wall_segments(summary["silo"].get("walls"))
    return w


def scene_walls(scene):
    """The open silo's walls from scene.json's "geometry" (docs/scenes.md: the
    lateral silo's orifice from `bottom` to `bottom + W` in the `side` wall; the
    two base orifices [-L/2 - W, -L/2] and [L/2, L/2 + W]); None for another
    silo or a geometry without its sizes."""
    g = scene.get("geometry") if isinstance(scene, dict) else None
    if not isinstance(g, dict):
        return None
    silo = g.get("silo", "lateral")
    hw, top, W = get_number(g, "half_width"), get_number(g, "wall_height"), get_number(g, "W")
    if hw is None or top is None or W is None:
        return None
    if silo == "lateral":
        b = get_number(g, "bottom")
        b = 3.5 if b is None else b
        xo = -hw if g.get("side") == "left" else hw
        return [(-hw, 0.0, hw, 0.0), (-xo, 0.0, -xo, top), (xo, 0.0, xo, b), (xo, b + W, xo, top)]
    if silo == "base_orifices":
        L = get_number(g, "L")
        L = 10.0 if L is None else L
        walls = [(-hw, 0.0, -hw, top), (hw, 0.0, hw, top), (-hw, 0.0, -L / 2 - W, 0.0), (L / 2 + W, 0.0, hw, 0.0)]
        if L > 0:
            walls.append((-L / 2, 0.0, L / 2, 0.0))
        return walls
    return None


def orifice_gaps(walls):
    """The orifices: the gaps between segments that lie on one vertical or
    horizontal line, as [(x0, y0, x1, y1)]."""
    lines = {}
    for x0, y0, x1, y1 in walls:
        if abs(x0 - x1) < 1e-9:
            lines.setdefault(("v", round(x0, 9)), []).append((min(y0, y1), max(y0, y1)))
        elif abs(y0 - y1) < 1e-9:
            lines.setdefault(("h", round(y0, 9)), []).append((min(x0, x1), max(x0, x1)))
    gaps = []
    for (kind, c), spans in lines.items():
        spans.sort()
        reach = spans[0][1]
        for lo, hi in spans[1:]:
            if lo > reach + 1e-9:
                gaps.append((c, reach, c, lo) if kind == "v" else (reach, c, lo, c))
            reach = max(reach, hi)
    return gaps


def get_number(d, *keys):
    """d[k] for the first key present whose value is a finite number, else None."""
    if not isinstance(d, dict):
        return None
    for k in keys:
        v = d.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
    return None


def flow_rate(summary):
    """(Q, error, drift, t_begin, t_end) from summary.json: the grainflow
    program's "flow_rate": {"total": {"Q", "block_error", "drift", "t_begin",
    "t_end"}}, or a top-level "Q" object (any may be None)."""
    if not isinstance(summary, dict):
        return None
    fr = summary.get("flow_rate")
    if isinstance(fr, dict) and isinstance(fr.get("total"), dict):
        q = fr["total"]
    elif isinstance(summary.get("Q"), dict):
        q = summary["Q"]
    else:
        return None
    rate = get_number(q, "rate", "Q")
    if rate is None:
        return None
    err = get_number(q, "block_error", "error", "standard_error")
    drift = q.get("drift") if isinstance(q.get("drift"), bool) else None
    t0 = get_number(q, "t_begin", "fit_from", "t0")
    t1 = get_number(q, "t_end", "fit_to", "t1")
    for where in (q, summary):
        for key in ("window", "fit_window"):
            w = where.get(key) if isinstance(where, dict) else None
            if isinstance(w, list) and len(w) == 2 and t0 is None:
                t0, t1 = float(w[0]), float(w[1])
            elif isinstance(w, dict) and t0 is None:
                t0, t1 = get_number(w, "t_begin", "from", "begin"), get_number(w, "t_end", "to", "end")
    return rate, err, drift, t0, t1


# ---- figures ------------------------------------------------------------------------


def save(fig, out, name):
    path = os.path.join(out, name)
    tmp = path + ".partial.png"
    fig.savefig(tmp, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    os.replace(tmp, path)  # whole or absent, as the run's other files
    note("wrote " + path)


def plot_snapshot(run, out, dpi, summary, scene):
    dumps = sorted(glob.glob(os.path.join(run, "dumps", "dump.*.lammpstrj")), key=dump_step)
    if not dumps:
        note("skip snapshot.png: no dumps/dump.<step>.lammpstrj in " + run)
        return
    path = dumps[-1]
    step, box, a = read_dump(path)
    x, y, r = a["x"], a["y"], a["radius"]
    if "speed" in a:
        speed, label = a["speed"], "body speed |v| [sqrt(g d)]"
    elif "vx" in a and "vy" in a:
        speed, label = np.hypot(a["vx"], a["vy"]), "circle speed [sqrt(g d)]"
    else:
        speed, label = np.zeros_like(x), "speed (no velocity columns)"
    walls, source = summary_walls(summary), "summary.json"
    if walls is None:
        walls, source = scene_walls(scene), "scene.json's geometry"
        if walls is not None:
            note("snapshot.png: no walls in summary.json: drawn from scene.json's geometry")
    # the view: the container's width, from its base to a little above the
    # highest circle (the walls often reach far above the bed), and every circle
    x0, x1 = box[0]
    y0, y1 = box[1]
    if len(x):
        x0, x1 = min(x0, (x - r).min()), max(x1, (x + r).max())
        y0 = min(y0, (y - r).min())
        y1 = min(y1, (y + r).max() + 0.1 * (x1 - x0))
        y1 = max(y1, (y + r).max())
    pad = 0.02 * (x1 - x0)
    x0, x1, y0, y1 = x0 - pad, x1 + pad, y0 - pad, y1 + pad
    aspect = (y1 - y0) / (x1 - x0)
    w = 7.0
    h = min(max(w * aspect * 0.85, 3.0), 14.0)
    fig, ax = plt.subplots(figsize=(w, h), dpi=dpi, layout="constrained")
    ec = EllipseCollection(2 * r, 2 * r, np.zeros_like(r), units="xy", offsets=np.column_stack([x, y]),
                           offset_transform=ax.transData, cmap="viridis", linewidths=0)
    ec.set_array(speed)
    ax.add_collection(ec)
    if walls:
        ax.add_collection(LineCollection([[(s[0], s[1]), (s[2], s[3])] for s in walls], colors="k", linewidths=1.5,
                                         zorder=3))
        ax.plot([], [], "k-", lw=1.5, label="walls (%s)" % source)
        for k, g in enumerate(orifice_gaps(walls)):  # above the circles passing through it
            ax.plot([g[0], g[2]], [g[1], g[3]], "--", color="red", lw=2.0, zorder=4,
                    label="orifice" if k == 0 else None)
        ax.legend(loc="upper right", fontsize="small")
    else:
        note("snapshot.png: no walls in summary.json nor a known geometry in scene.json: the container drawn")
        ax.plot([box[0][0], box[0][0], box[0][1], box[0][1]], [box[1][1], box[1][0], box[1][0], box[1][1]], "k--",
                lw=0.8, label="container (no walls in summary.json/scene.json)")
        ax.legend(loc="upper right", fontsize="small")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [d]")
    ax.set_ylabel("y [d]")
    ax.set_title("%s: step %d, %d circles" % (os.path.basename(path), step, len(x)))
    fig.colorbar(ec, ax=ax, label=label, shrink=0.8)
    save(fig, out, "snapshot.png")


# the curves of each kind's discharged mass: not C0 (the total) nor C1 (the fit)
KIND_COLOURS = ["C2", "C4", "C5", "C6", "C8", "C9", "C3"]


def plot_discharge(run, out, dpi, summary):
    p = os.path.join(run, "discharge.csv")
    t = m = kinds = dm = None
    source = ""
    table = read_csv(p)
    if table is not None:
        header, rows = table
        t = numeric_column(p, header, rows, ["time", "t"])
        m = numeric_column(p, header, rows, ["mass"])
        if t is None or m is None:
            raise RunError("%s: needs columns 'time' and 'mass' (has %s)" % (p, ", ".join(header)))
        order = np.argsort(t, kind="stable")
        plain = [strip_unit(h).lower() for h in header]
        kinds = np.array([r[plain.index("kind")] for r in rows])[order] if "kind" in plain else None
        t, dm = t[order], m[order]
        m = np.cumsum(dm)
        source = "discharge.csv (%d events)" % len(t)
    else:
        ts = os.path.join(run, "timeseries.csv")
        table = read_csv(ts)
        if table is None:
            note("skip discharge.png: no discharge.csv nor timeseries.csv in " + run)
            return
        header, rows = table
        t = numeric_column(ts, header, rows, ["t", "time"])
        m = numeric_column(ts, header, rows, ["discharged_mass", "discharged mass", "mass"])
        if t is None or m is None:
            note("skip discharge.png: no discharge.csv, and timeseries.csv has no time and discharged mass columns")
            return
        source = "timeseries.csv"
    fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=dpi, layout="constrained")
    if len(t):
        ax.step(np.concatenate([[0.0], t]), np.concatenate([[0.0], m]), where="post", lw=1.2, color="C0",
                label="discharged mass (%s)" % source)
        if kinds is not None and len(set(kinds)) > 1:  # each kind's share (a mixture)
            for k, name in enumerate(sorted(set(kinds))):
                sel = kinds == name
                ax.step(np.concatenate([[0.0], t[sel]]), np.concatenate([[0.0], np.cumsum(dm[sel])]), where="post",
                        lw=0.8, color=KIND_COLOURS[k % len(KIND_COLOURS)], label="%ss" % name)
    else:
        ax.text(0.5, 0.5, "no body discharged", transform=ax.transAxes, ha="center")
    q = flow_rate(summary)
    title = "discharge"
    if q is not None:
        rate, err, drift, t0, t1 = q
        if t0 is None and len(t):
            t0 = float(t[0])
        if t1 is None and len(t):
            t1 = float(t[-1])
        title = "Q = %.4g" % rate + (" +- %.2g" % err if err is not None else "") + " [M / sqrt(d/g)]"
        if drift:
            title += " (DRIFT: not steady over the window)"
        if t0 is not None and t1 is not None and len(t):
            # the intercept of observe::FlowRate's fit: least squares on M(t)
            # sampled at 400 times across the window (M counts the events at
            # or before each time), for which Q is the slope
            tk = np.linspace(t0, t1, 400)
            mk = np.concatenate([[0.0], m])[np.searchsorted(t, tk, side="right")]
            c = float(np.mean(mk) - rate * np.mean(tk))
            tt = np.array([t0, t1])
            ax.plot(tt, c + rate * tt, "-", color="C1", lw=2, label="fit: Q over t = %.3g .. %.3g" % (t0, t1))
            ax.axvspan(t0, t1, color="C1", alpha=0.08)
    else:
        note("discharge.png: no Q in summary.json, no fitted line")
    ax.set_xlabel("t [sqrt(d/g)]")
    ax.set_ylabel("discharged mass [M]")
    ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize="small")
    ax.grid(alpha=0.3)
    save(fig, out, "discharge.png")


def plot_timeseries(run, out, dpi):
    p = os.path.join(run, "timeseries.csv")
    table = read_csv(p)
    if table is None:
        note("skip timeseries.png: no timeseries.csv in " + run)
        return
    header, rows = table
    plain = [strip_unit(h).lower() for h in header]
    tname = next((n for n in ("t", "time") if n in plain), None)
    if tname is None:
        raise RunError("%s: no time column 't' or 'time' (has %s)" % (p, ", ".join(header)))
    t = numeric_column(p, header, rows, [tname])
    cols = [h for h in header if strip_unit(h).lower() != tname]
    if not cols or not len(t):
        note("skip timeseries.png: %s has no rows or no columns besides time" % p)
        return
    fig, axes = plt.subplots(len(cols), 1, figsize=(6.5, 1.8 * len(cols) + 0.8), dpi=dpi, sharex=True,
                             layout="constrained", squeeze=False)
    for ax, h in zip(axes[:, 0], cols):
        ax.plot(t, numeric_column(p, header, rows, [strip_unit(h)]), lw=1)
        ax.set_ylabel(h, fontsize="small")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [sqrt(d/g)]")
    save(fig, out, "timeseries.png")


# the study's maps: (file name, title, the field names that hold it in fields.csv)
FIELD_MAPS = [
    ("area_fraction", "area fraction phi", ["phi", "area_fraction"]),
    ("velocity", "velocity", ["velocity"]),
    ("pressure", "pressure P", ["pressure"]),
    ("shear_stress", "shear stress |tau|", ["shear_stress"]),
    ("granular_temperature", "granular temperature T_g", ["granular_temperature"]),
]


def read_fields(p):
    """(x, y, {name: (unit, 2D array [ny, nx])}) of a fields.csv (x fastest)."""
    table = read_csv(p)
    if table is None:
        return None
    header, rows = table
    if len(header) < 3 or strip_unit(header[0]) != "x" or strip_unit(header[1]) != "y":
        raise RunError("%s: the header must start 'x [d],y [d]', got '%s'" % (p, ",".join(header[:2])))
    try:
        data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    except ValueError as e:
        raise RunError("%s: not all numbers: %s" % (p, e))
    if not len(data):
        raise RunError("%s: no grid points" % p)
    xs, ys = np.unique(data[:, 0]), np.unique(data[:, 1])
    nx, ny = len(xs), len(ys)
    if nx * ny != len(data) or not np.array_equal(data[:nx, 0], xs):
        raise RunError("%s: %d rows are not a %d x %d grid with x fastest" % (p, len(data), nx, ny))
    fields = {}
    for k, h in enumerate(header[2:], start=2):
        fields[strip_unit(h)] = (unit_of(h), data[:, k].reshape(ny, nx))
    return xs, ys, fields


def plot_fields(run, out, dpi):
    p = os.path.join(run, "fields.csv")
    f = read_fields(p)
    if f is None:
        note("skip the field maps: no fields.csv in " + run)
        return
    xs, ys, fields = f
    h = xs[1] - xs[0] if len(xs) > 1 else 1.0
    extent = [xs[0] - h / 2, xs[-1] + h / 2, ys[0] - h / 2, ys[-1] + h / 2]
    # ratio fields (velocity, T_g) are 0 where no frame was valid: masked
    valid = fields.get("frames_valid", (None, None))[1]
    # the view: up to the highest row that holds material (phi > 0.02; the
    # grid often reaches far above the bed)
    top = extent[3]
    if "phi" in fields:
        rows = np.nonzero((fields["phi"][1] > 0.02).any(axis=1))[0]
        if len(rows):
            top = min(extent[3], ys[rows[-1]] + h / 2 + 2 * h)
    aspect = (top - extent[2]) / (extent[1] - extent[0])
    for fname, title, names in FIELD_MAPS:
        name = next((n for n in names if n in fields or n + "_x" in fields), None)
        if name is None:
            note("skip field_%s.png: fields.csv has no %s" % (fname, " or ".join(names)))
            continue
        fig, ax = plt.subplots(figsize=(6.5, min(max(5.5 * aspect, 3.0), 12.0)), dpi=dpi, layout="constrained")
        if name + "_x" in fields:
            unit, vx = fields[name + "_x"]
            vy = fields[name + "_y"][1]
            z = np.hypot(vx, vy)
            label = "|%s| [%s]" % (name, unit)
        else:
            unit, z = fields[name]
            vx = vy = None
            label = "%s [%s]" % (name, unit)
        ratio = name in ("velocity", "speed", "granular_temperature")
        zm = np.ma.masked_where(valid == 0, z) if (ratio and valid is not None) else np.ma.masked_invalid(z)
        norm = None
        pos = zm.compressed()
        pos = pos[pos > 0]
        if name == "granular_temperature" and len(pos) and pos.max() / pos.min() > 100:
            norm = LogNorm(vmin=max(pos.min(), pos.max() * 1e-4), vmax=pos.max())
        im = ax.imshow(zm, origin="lower", extent=extent, cmap="viridis" if name == "phi" else "plasma", norm=norm,
                       interpolation="nearest")
        if vx is not None:
            # one arrow every few grid points (about 25 across), on valid points
            s = max(1, len(xs) // 25)
            X, Y = np.meshgrid(xs, ys)
            sel = (slice(None, None, s), slice(None, None, s))
            keep = np.ones_like(vx, dtype=bool) if valid is None else valid > 0
            U = np.where(keep, vx, np.nan)[sel]
            V = np.where(keep, vy, np.nan)[sel]
            vmax = np.nanmax(np.hypot(U, V)) if np.isfinite(U).any() else 0.0
            if vmax > 0:  # the longest arrow as long as the spacing of the arrows
                ax.quiver(X[sel], Y[sel], U, V, color="w", angles="xy", scale_units="xy", scale=vmax / (s * h),
                          width=0.003)
        ax.set_aspect("equal")
        ax.set_ylim(extent[2], top)
        ax.set_xlabel("x [d]")
        ax.set_ylabel("y [d]")
        ax.set_title("%s (fields.csv)" % title)
        fig.colorbar(im, ax=ax, label=label, shrink=0.8)
        save(fig, out, "field_%s.png" % fname)


# ---- main ---------------------------------------------------------------------------


def main(argv):
    ap = argparse.ArgumentParser(prog="plot_run.py", description="Figures of a grainflow run folder.")
    ap.add_argument("run_dir", metavar="RUN_DIR", help="the run folder (grainflow run SCENE.json --out RUN_DIR)")
    ap.add_argument("--out", help="where the PNGs go (default RUN_DIR/figures)")
    ap.add_argument("--dpi", type=int, default=120, help="resolution of the PNGs (default 120)")
    a = ap.parse_args(argv)
    run = a.run_dir
    if not os.path.exists(run):
        sys.stderr.write("plot_run.py: error: RUN_DIR '%s' does not exist\n" % run)
        return 1
    if not os.path.isdir(run):
        sys.stderr.write("plot_run.py: error: RUN_DIR '%s' is not a directory\n" % run)
        return 1
    known = ["summary.json", "scene.json", "discharge.csv", "timeseries.csv", "fields.csv"]
    present = [k for k in known if os.path.exists(os.path.join(run, k))]
    dumps = glob.glob(os.path.join(run, "dumps", "dump.*.lammpstrj"))
    if not present and not dumps:
        sys.stderr.write("plot_run.py: error: RUN_DIR '%s' holds no run outputs (none of %s, nor "
                         "dumps/dump.<step>.lammpstrj): is it a run folder?\n" % (run, ", ".join(known)))
        return 1
    if a.dpi < 20 or a.dpi > 1200:
        sys.stderr.write("plot_run.py: error: --dpi must be in [20, 1200], got %d\n" % a.dpi)
        return 2
    out = a.out or os.path.join(run, "figures")
    os.makedirs(out, exist_ok=True)
    errors = []
    summary = scene = None
    try:
        summary = read_json(os.path.join(run, "summary.json"))
    except RunError as e:
        errors.append(str(e))
    try:
        scene = read_json(os.path.join(run, "scene.json"))
    except RunError as e:
        errors.append(str(e))
    if summary is None:
        note("no summary.json: no fitted line, no walls from it")
    jobs = [
        lambda: plot_snapshot(run, out, a.dpi, summary, scene),
        lambda: plot_discharge(run, out, a.dpi, summary),
        lambda: plot_timeseries(run, out, a.dpi),
        lambda: plot_fields(run, out, a.dpi),
    ]
    for job in jobs:
        try:
            job()
        except (RunError, OSError) as e:
            errors.append(str(e))
    for e in errors:
        sys.stderr.write("plot_run.py: error: %s\n" % e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
