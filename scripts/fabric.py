#!/usr/bin/env python3
"""The bed's fabric against the flow rate over a discharge (docs/accuracy.md,
"Why the mixture's transient is long").

    python3 scripts/fabric.py RUN_DIR [--window T] [--json FILE]
    python3 scripts/fabric.py --report KEPT [--update DOC]

For every dump of a run folder (dumps/dump.<step>.lammpstrj, docs/outputs.md),
at its time t = step * dt (dt: scene.json's dt, else 1e-4), one row:

  Q           discharged mass per unit time over [t, t + T) (discharge.csv;
              T: --window, default the interval between the dumps); empty
              where the events do not cover the window
  H           the bed's height: the height below which 99 % of the circles'
              centres lie
  per region  phi: the area of the circles whose centres lie inside over the
              region's area; cos2: the dumbbells' mean cos 2 phi, phi the
              angle of the axis (the line through a body's two circles'
              centres) to the x axis (+1 all lying flat, -1 all upright, 0 no
              preference); S2: |<exp(2 i phi)>|, the nematic order; fresh:
              the fraction of the region's bodies that have left the silo at
              least once before t (discharge.csv) and came back by the
              reinsertion

Regions, from scene.json's geometry (the silos of docs/scenes.md):
  orifice   lateral: the square of side 2 W against the orifice (x within 2 W
            of the wall with the orifice, y from bottom to bottom + 2 W);
            base_orifices: the rectangle above the orifices, |x| <= L/2 + W,
            0 <= y <= 2 W
  band      the whole width between 0.2 H and 0.8 H

A body is in a region when its centre (the mean of its circles) is.

--report KEPT reads every KEPT/<sweep>/<run>/fabric.json (written by
scripts/collect_study.sh with --json) and prints one row per run: Q over
t = 0 .. 10, 10 .. 40 and 40 .. 100 (the mean of the windows starting there), the band's cos2 and phi
at t = 0, 40 and the last dump, the orifice region's phi at t = 0 and its
mean after t = 10; --update DOC puts that table between DOC's
<!-- fabric:begin --> and <!-- fabric:end --> lines.

Exit status: 0 when the table was written, 1 on a missing or malformed input (the
file and what is wrong with it), 2 on bad arguments.
"""

import argparse
import cmath
import csv
import glob
import json
import math
import os
import re
import sys


class InputError(Exception):
    pass


def read_dump(path):
    """(step, {column: [values]}) of one LAMMPS text dump."""
    try:
        with open(path) as f:
            lines = f.read().split("\n")
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}")
    try:
        if lines[0] != "ITEM: TIMESTEP" or lines[2] != "ITEM: NUMBER OF ATOMS":
            raise ValueError("no TIMESTEP / NUMBER OF ATOMS items")
        step, n = int(lines[1]), int(lines[3])
        at = next(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
        names = lines[at].split()[2:]
        for c in ("mol", "type", "x", "y", "radius"):
            if c not in names:
                raise ValueError(f"no column '{c}'")
        rows = [l.split() for l in lines[at + 1 : at + 1 + n]]
        if len(rows) != n or any(len(r) != len(names) for r in rows):
            raise ValueError(f"{n} atoms announced, the rows do not match")
        cols = {c: [float(r[k]) for r in rows] for k, c in enumerate(names)}
    except (ValueError, IndexError, StopIteration) as e:
        raise InputError(f"{path}: not a LAMMPS text dump ({e})")
    return step, cols


def read_events(path):
    """[(time, body, mass)] of discharge.csv, or None when the file is absent."""
    if not os.path.exists(path):
        return None
    try:
        with open(path, newline="") as f:
            r = csv.DictReader(f)
            if not r.fieldnames or not {"time", "body", "mass"} <= set(r.fieldnames):
                raise ValueError("needs the columns time, body, mass")
            return [(float(e["time"]), int(e["body"]), float(e["mass"])) for e in r]
    except (ValueError, TypeError) as e:
        raise InputError(f"{path}: {e}")


def regions_of(geometry, H):
    """{name: (x0, x1, y0, y1)} of the scene's silo."""
    silo = geometry.get("silo", "lateral")
    hw, W = float(geometry["half_width"]), float(geometry["W"])
    if silo == "lateral":
        b = float(geometry.get("bottom", 3.5))
        if geometry.get("side", "right") == "right":
            orifice = (hw - 2 * W, hw, b, b + 2 * W)
        else:
            orifice = (-hw, -hw + 2 * W, b, b + 2 * W)
    elif silo == "base_orifices":
        half = float(geometry.get("L", 10)) / 2 + W
        orifice = (-half, half, 0.0, 2 * W)
    else:
        raise InputError(f"scene.json: geometry.silo = '{silo}': fabric.py knows lateral and base_orifices")
    return {"orifice": orifice, "band": (-hw, hw, 0.2 * H, 0.8 * H)}


def bodies(cols):
    """One entry per body: centre, circle area sum, axis angle (dumbbells) or None."""
    by = {}
    for k in range(len(cols["mol"])):
        m = int(cols["mol"][k])
        by.setdefault(m, []).append(k)
    out = {}
    for m, ks in by.items():
        xs = [cols["x"][k] for k in ks]
        ys = [cols["y"][k] for k in ks]
        area = sum(math.pi * cols["radius"][k] ** 2 for k in ks)
        axis = None
        if len(ks) == 2 and int(cols["type"][ks[0]]) == 2:
            axis = math.atan2(ys[1] - ys[0], xs[1] - xs[0])
        out[m] = (sum(xs) / len(xs), sum(ys) / len(ys), area, axis)
    return out


def region_stats(bs, box, left_before):
    x0, x1, y0, y1 = box
    area, n, fresh, z = 0.0, 0, 0, []
    for m, (x, y, a, axis) in bs.items():
        if x0 <= x <= x1 and y0 <= y <= y1:
            area += a
            n += 1
            fresh += m in left_before
            if axis is not None:
                z.append(cmath.exp(2j * axis))
    mean = sum(z) / len(z) if z else None
    return {
        "bodies": n,
        "phi": area / ((x1 - x0) * (y1 - y0)),
        "cos2": mean.real if mean is not None else None,
        "S2": abs(mean) if mean is not None else None,
        "fresh": fresh / n if n else None,
    }


def fabric(run, window=None):
    scene_path = os.path.join(run, "scene.json")
    try:
        with open(scene_path) as f:
            scene = json.load(f)
        geometry = scene["geometry"]
    except OSError as e:
        raise InputError(f"{scene_path}: {e.strerror}")
    except (ValueError, KeyError) as e:
        raise InputError(f"{scene_path}: not a scene with a geometry ({e})")
    dt = float(scene.get("dt", 1e-4))
    dumps = glob.glob(os.path.join(run, "dumps", "dump.*.lammpstrj"))
    if not dumps:
        raise InputError(f"{os.path.join(run, 'dumps')}: no dump.<step>.lammpstrj")
    dumps.sort(key=lambda p: int(re.search(r"dump\.(\d+)\.lammpstrj$", p).group(1)))
    events = read_events(os.path.join(run, "discharge.csv"))
    frames = [read_dump(p) for p in dumps]
    times = [s * dt for s, _ in frames]
    if window is None:
        window = times[1] - times[0] if len(times) > 1 else None
    last_event = max((e[0] for e in events), default=-1.0) if events else -1.0
    rows = []
    for t, (_, cols) in zip(times, frames):
        ys = sorted(cols["y"])
        H = ys[min(len(ys) - 1, int(0.99 * len(ys)))]
        bs = bodies(cols)
        left = {b for (te, b, _) in events if te < t} if events else set()
        q = None
        if events is not None and window and t + window <= last_event + 1e-12:
            q = sum(m for (te, _, m) in events if t <= te < t + window) / window
        row = {"t": t, "Q": q, "H": H}
        for name, box in regions_of(geometry, H).items():
            row[name] = region_stats(bs, box, left)
        rows.append(row)
    return {"run": run, "window": window, "rows": rows}


def fmt(v, spec):
    return "" if v is None else format(v, spec)


def table(result):
    out = [
        f"fabric of {result['run']} (Q over windows of {fmt(result['window'], 'g')})",
        "",
        "| t | Q | H | orifice phi | orifice cos2 | orifice S2 | orifice fresh | band phi | band cos2 | band S2 | band fresh |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        o, b = r["orifice"], r["band"]
        out.append(
            "| "
            + " | ".join(
                [fmt(r["t"], "g"), fmt(r["Q"], ".1f"), fmt(r["H"], ".0f")]
                + [fmt(g["phi"], ".3f") + " | " + fmt(g["cos2"], "+.3f") + " | " + fmt(g["S2"], ".3f") + " | "
                   + fmt(g["fresh"], ".3f") for g in (o, b)]
            )
            + " |"
        )
    return "\n".join(out)


def at(rows, t):
    """The row of the dump nearest to t."""
    return min(rows, key=lambda r: abs(r["t"] - t))


def mean_of(values):
    v = [x for x in values if x is not None]
    return sum(v) / len(v) if v else None


def report(kept):
    files = sorted(glob.glob(os.path.join(kept, "*", "*", "fabric.json")))
    if not files:
        raise InputError(f"{kept}: no <sweep>/<run>/fabric.json")
    out = [
        "| run | Q 0..10 | Q 10..40 | Q 40..100 | band cos2 t=0 | t=40 | last | band phi t=0 | last | orifice phi t=0 | after 10 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for f in files:
        try:
            with open(f) as fh:
                rows = json.load(fh)["rows"]
            name = os.path.basename(os.path.dirname(f))
            first, mid, last = rows[0], at(rows, 40), rows[-1]
            q_early = mean_of(r["Q"] for r in rows if r["t"] < 10 - 1e-9)
            q_mid = mean_of(r["Q"] for r in rows if 10 - 1e-9 <= r["t"] < 40 - 1e-9)
            q_late = mean_of(r["Q"] for r in rows if 40 - 1e-9 <= r["t"] < 100 - 1e-9)
            orifice_late = mean_of(r["orifice"]["phi"] for r in rows if r["t"] >= 10 - 1e-9)
        except (OSError, ValueError, KeyError, IndexError, TypeError) as e:
            raise InputError(f"{f}: not a fabric.py --json file ({e})")
        out.append("| " + " | ".join([
            name, fmt(q_early, ".1f"), fmt(q_mid, ".1f"), fmt(q_late, ".1f"),
            fmt(first["band"]["cos2"], "+.3f"), fmt(mid["band"]["cos2"], "+.3f"), fmt(last["band"]["cos2"], "+.3f"),
            fmt(first["band"]["phi"], ".3f"), fmt(last["band"]["phi"], ".3f"),
            fmt(first["orifice"]["phi"], ".3f"), fmt(orifice_late, ".3f")]) + " |")
    return "\n".join(out)


def update(doc, block):
    try:
        with open(doc) as f:
            text = f.read()
    except OSError as e:
        raise InputError(f"{doc}: {e.strerror}")
    new, n = re.subn(r"(<!-- fabric:begin -->\n)(?:.*?\n)?(<!-- fabric:end -->)",
                     lambda m: m.group(1) + block + "\n" + m.group(2), text, count=1, flags=re.S)
    if n != 1:
        raise InputError(f"{doc}: no <!-- fabric:begin --> ... <!-- fabric:end --> block")
    with open(doc + ".tmp", "w") as f:
        f.write(new)
    os.replace(doc + ".tmp", doc)


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", nargs="?", help="a grainflow run folder (scene.json, dumps/, discharge.csv)")
    p.add_argument("--window", type=float, help="the window of Q (default: the dumps' interval)")
    p.add_argument("--json", help="also write the rows to this file")
    p.add_argument("--report", metavar="KEPT", help="the table of every KEPT/<sweep>/<run>/fabric.json")
    p.add_argument("--update", metavar="DOC", help="with --report: write the table into DOC's fabric block")
    a = p.parse_args(argv)
    if (a.run is None) == (a.report is None):
        p.error("give a run folder or --report KEPT (one of the two)")
    if a.update and not a.report:
        p.error("--update needs --report")
    if a.window is not None and not a.window > 0:
        p.error(f"--window = {a.window}: must be > 0")
    try:
        if a.report:
            block = report(a.report)
            print(block)
            if a.update:
                update(a.update, block)
            return 0
        result = fabric(a.run, a.window)
    except InputError as e:
        print(f"fabric.py: {e}", file=sys.stderr)
        return 1
    print(table(result))
    if a.json:
        with open(a.json + ".tmp", "w") as f:
            json.dump(result, f, indent=1)
        os.replace(a.json + ".tmp", a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
