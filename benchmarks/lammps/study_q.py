#!/usr/bin/env python3
"""study_q.py: the flow rates of benchmarks/lammps/study_q.sh's runs, each code's
mean Q per composition with its uncertainty, the codes' difference, the
transient from the opening, and the beds (benchmarks/README.md, "study_q.sh").

    python3 benchmarks/lammps/study_q.py OUT [--block 6] [--window 5] [--json F] [--md F]

OUT is the folder `study_q.sh manifest OUT` made. Every run folder OUT/runs/*
with a result.json (written when its manifest line completed) is read; the
others are listed as missing. It writes OUT/study_q.json and OUT/study_q.md
(or --json, --md) and prints the markdown.

A run is one code discharging one bed: its events (grainflow: discharge.csv of
its run folder; LAMMPS: events.csv of reinsert.py, the same columns) give the
discharged mass against time. Q is mass per unit time (every body of the
study has mass pi/2, so Q / (pi/2) is bodies per time unit).

Per run, over its steady window [warm, end] (warm: result.json's, the
transient the manifest skipped):
  Q_r      the discharged mass in the window over its length (a count, not a
           fit: the same estimator for both codes);
  blocks   the window cut into B blocks of --block time units (default 6, so
           30 units give 5 blocks), Q_b each, and the block error
           s_r = std(Q_b) / sqrt(B). Blocks of 6 units are long against the
           discharge's short-time anticorrelation, but docs/accuracy.md
           ("Statistical accuracy of Q") measured sigma(tau) still growing up to
           the longest blocks for the discs (slow fluctuations): one run's block
           error understates its error.
Per group (code, variant, composition) of n runs (the seeds: each its own bed,
independent realisations):
  Q        the mean of the Q_r;
  e_seeds  std(Q_r) / sqrt(n): the spread between the runs, which holds every
           fluctuation longer than the blocks and the differences between beds,
           unbiased, but with only n - 1 degrees of freedom;
  e_blocks sqrt(sum s_r^2) / n: the block errors combined, n (B - 1) degrees
           of freedom, blind to fluctuations longer than a block;
  e        max(e_seeds, e_blocks): the quoted error (with one run: e_blocks,
           flagged). F = (e_seeds / e_blocks)^2 says how much of the spread the
           blocks miss (about 1 when they see all of it).
Comparisons (per composition; a pair of groups):
  unpaired z = (Q_a - Q_b) / sqrt(e_a^2 + e_b^2), with the ratio Q_b / Q_a;
  paired   (both groups ran the same seeds' beds: grainflow and LAMMPS from the
           same beds, LAMMPS with and without the 2D inertia): d_s = Q_a,s -
           Q_b,s per seed, its mean and std(d_s) / sqrt(n); sharing the bed
           removes the bed-to-bed part of the difference's error, so it is the
           sharper test of the codes on the same beds (n - 1 degrees of freedom:
           the two-sided 95 % t quantile is printed beside it).
Transient: Q in consecutive windows of --window time units (default 5) from the
opening, each run's and the mean over the group's runs with std / sqrt(n).
Beds: from each run's bed (grainflow's exported data file, or LAMMPS' settled
one) the height (the highest circle top), the area fraction of the circles in
the band 0.2 H .. 0.8 H over the silo's width, and for the dumbbells the
nematic order <cos 2 theta> against the horizontal (theta the axis angle; +1
all lying, -1 all standing, 0 isotropic) in that band.
"""
import argparse
import csv
import json
import math
import os
import sys

# two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom
T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
       2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t95(dof):
    return T95[dof - 1] if 1 <= dof <= len(T95) else 1.96


def mean(v):
    return sum(v) / len(v)


def std(v):
    """Sample standard deviation (n - 1); 0 for one value."""
    if len(v) < 2:
        return 0.0
    m = mean(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))


def read_events(path):
    """(time, mass, kind) of every event of a discharge.csv-style file."""
    out = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            out.append((float(row["time"]), float(row["mass"]), row["kind"]))
    return out


def read_data_bodies(path):
    """The bodies of a LAMMPS data file as lammps_export or write_data writes it:
    per body (x, y, n_circles, theta, top, area); circles grouped by molecule."""
    atoms, mols = {}, {}
    section = None
    with open(path) as f:
        for line in f:
            s = line.split("#")[0].strip()
            if not s:
                continue
            w = s.split()
            if w[0] in ("Atoms", "Velocities", "Molecules", "Masses", "Bonds", "Ellipsoids"):
                section = w[0]
                continue
            if section == "Atoms" and len(w) >= 7:
                # id type diameter density x y z [ix iy iz]
                atoms[int(w[0])] = (float(w[2]) / 2, float(w[4]), float(w[5]))
            elif section == "Molecules" and len(w) >= 2:
                mols[int(w[0])] = int(w[1])
    bodies = {}
    for i, (r, x, y) in atoms.items():
        key = mols.get(i, 0)
        key = ("m", key) if key > 0 else ("a", i)
        bodies.setdefault(key, []).append((r, x, y))
    out = []
    for circles in bodies.values():
        n = len(circles)
        cx = mean([c[1] for c in circles])
        cy = mean([c[2] for c in circles])
        theta = math.atan2(circles[1][2] - circles[0][2], circles[1][1] - circles[0][1]) if n == 2 else None
        top = max(c[2] + c[0] for c in circles)
        area = sum(math.pi * c[0] ** 2 for c in circles)
        out.append((cx, cy, n, theta, top, area))
    return out


def bed_stats(path, half_width):
    """Height, band area fraction and dumbbell order of a bed's data file."""
    b = read_data_bodies(path)
    # the bed: the bodies inside the silo (a LAMMPS bed written after settling has all inside)
    inside = [x for x in b if abs(x[0]) <= half_width and x[1] >= 0]
    h = max(x[4] for x in inside)
    lo, hi = 0.2 * h, 0.8 * h
    band = [x for x in inside if lo <= x[1] < hi]
    phi = sum(x[5] for x in band) / (2 * half_width * (hi - lo))
    db = [x[3] for x in band if x[3] is not None]
    order = mean([math.cos(2 * t) for t in db]) if db else None
    return {"bodies": len(inside), "height": h, "band": [lo, hi], "area_fraction": phi,
            "dumbbells_in_band": len(db), "nematic_cos2theta": order}


def analyse_run(res, block, window):
    ev = read_events(res["events"])
    t_end, warm = float(res["end_time"]), float(res["warm"])
    length = t_end - warm
    mass = sum(m for t, m, k in ev if warm <= t < t_end)
    q = mass / length if length > 0 else float("nan")
    nb = int(length // block + 1e-9) if length > 0 else 0
    qb = []
    for b in range(nb):
        a, z = warm + b * block, warm + (b + 1) * block
        qb.append(sum(m for t, m, k in ev if a <= t < z) / block)
    # the blocks cover [warm, warm + nb block]; Q_r is of the whole window
    s = std(qb) / math.sqrt(nb) if nb >= 2 else float("nan")
    kinds = {}
    for t, m, k in ev:
        if warm <= t < t_end:
            kinds[k] = kinds.get(k, 0.0) + m
    nw = int(t_end // window + 1e-9)
    trans = [sum(m for t, m, k in ev if w * window <= t < (w + 1) * window) / window for w in range(nw)]
    return {"Q": q, "blocks": qb, "block_error": s, "window": [warm, t_end], "events": len(ev),
            "Q_kind": {k: v / length for k, v in kinds.items()}, "transient": trans}


def group_stats(runs):
    qs = [r["Q"] for r in runs]
    n = len(qs)
    q = mean(qs)
    e_seeds = std(qs) / math.sqrt(n) if n >= 2 else float("nan")
    be = [r["block_error"] for r in runs if not math.isnan(r["block_error"])]
    e_blocks = math.sqrt(sum(s * s for s in be)) / len(be) if be else float("nan")
    cand = [e for e in (e_seeds, e_blocks) if not math.isnan(e)]
    e = max(cand) if cand else float("nan")
    f = (e_seeds / e_blocks) ** 2 if n >= 2 and e_blocks > 0 else None
    nw = min(len(r["transient"]) for r in runs)
    trans = []
    for w in range(nw):
        v = [r["transient"][w] for r in runs]
        trans.append({"Q": mean(v), "error": std(v) / math.sqrt(len(v)) if len(v) >= 2 else None})
    kinds = {}
    for k in sorted({k for r in runs for k in r["Q_kind"]}):
        v = [r["Q_kind"].get(k, 0.0) for r in runs]
        kinds[k] = {"Q": mean(v), "error": std(v) / math.sqrt(len(v)) if len(v) >= 2 else None}
    return {"n": n, "seeds": [r["seed"] for r in runs], "Q": q, "error": e, "relative_error": e / q if q else None,
            "e_seeds": e_seeds, "e_blocks": e_blocks, "F": f, "single_run": n < 2, "Q_runs": qs,
            "transient": trans, "Q_kind": kinds}


def compare(a, b, ra, rb):
    """a, b: group stats; ra, rb: their runs by seed (for the paired test)."""
    out = {"Q_a": a["Q"], "Q_b": b["Q"], "ratio_b_over_a": b["Q"] / a["Q"] if a["Q"] else None}
    d = a["Q"] - b["Q"]
    err = math.sqrt(a["error"] ** 2 + b["error"] ** 2) if not (math.isnan(a["error"]) or math.isnan(b["error"])) else None
    out.update(difference=d, error=err, z=d / err if err else None)
    common = sorted(set(ra) & set(rb))
    if len(common) >= 2:
        ds = [ra[s]["Q"] - rb[s]["Q"] for s in common]
        e = std(ds) / math.sqrt(len(ds))
        out["paired"] = {"seeds": common, "difference": mean(ds), "error": e, "z": mean(ds) / e if e else None,
                         "t95": t95(len(ds) - 1), "per_seed": ds}
    return out


LABEL = {("grainflow", "bed"): "grainflow, its bed",
         ("lammps", "bed"): "LAMMPS, grainflow's bed",
         ("lammps", "bed-i2d"): "LAMMPS (2D inertia), grainflow's bed",
         ("lammps", "fill"): "LAMMPS, its own fill",
         ("lammps", "fill-i2d"): "LAMMPS (2D inertia), its own fill"}
# the comparisons: (name, group a, group b)
PAIRS = [("grainflow - LAMMPS, same beds", ("grainflow", "bed"), ("lammps", "bed")),
         ("grainflow - LAMMPS 2D inertia, same beds", ("grainflow", "bed"), ("lammps", "bed-i2d")),
         ("LAMMPS 2D inertia - LAMMPS, same beds (the inertia's effect)", ("lammps", "bed-i2d"), ("lammps", "bed")),
         ("grainflow - LAMMPS, each from its own fill", ("grainflow", "bed"), ("lammps", "fill")),
         ("LAMMPS from grainflow's bed - from its own fill (the bed's effect)", ("lammps", "bed"), ("lammps", "fill")),
         ("LAMMPS 2D inertia: grainflow's bed - its own fill", ("lammps", "bed-i2d"), ("lammps", "fill-i2d"))]


def fmt(x, p=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return ("%%.%dg" % p) % x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="the folder of study_q.sh manifest")
    ap.add_argument("--block", type=float, default=6.0, help="block length [time units] (default 6)")
    ap.add_argument("--window", type=float, default=5.0, help="transient window [time units] (default 5)")
    ap.add_argument("--json", help="output JSON (default OUT/study_q.json)")
    ap.add_argument("--md", help="output markdown (default OUT/study_q.md)")
    a = ap.parse_args()
    runs_dir = os.path.join(a.out, "runs")
    if not os.path.isdir(runs_dir):
        sys.exit("study_q.py: no %s (run study_q.sh manifest %s first)" % (runs_dir, a.out))
    plan = {}
    plan_path = os.path.join(a.out, "plan.json")
    if os.path.exists(plan_path):
        with open(plan_path) as f:
            plan = json.load(f)
    runs, missing = [], []
    expected = plan.get("runs") or sorted(os.listdir(runs_dir))
    for name in expected:
        rp = os.path.join(runs_dir, name, "result.json")
        if not os.path.exists(rp):
            missing.append(name)
            continue
        with open(rp) as f:
            res = json.load(f)
        res["events"] = os.path.join(runs_dir, name, res["events"])
        r = analyse_run(res, a.block, a.window)
        r.update(name=name, code=res["code"], variant=res["variant"], composition=res["composition"],
                 seed=res["seed"], cpu_seconds=res.get("cpu_seconds"), body_steps_per_cpu_second=res.get("body_steps_per_cpu_second"))
        bed = res.get("bed_data")
        r["bed_data"] = os.path.join(runs_dir, name, bed) if bed else None
        r["Q_grainflow_fit"] = res.get("Q_grainflow_fit")
        if bed:
            try:
                r["bed"] = bed_stats(os.path.join(runs_dir, name, bed), float(res.get("half_width", 50)))
            except (OSError, ValueError, IndexError) as e:
                r["bed"] = {"error": str(e)}
        runs.append(r)
    groups = {}
    for r in runs:
        groups.setdefault((r["composition"], r["code"], r["variant"]), []).append(r)
    stats = {k: group_stats(sorted(v, key=lambda r: r["seed"])) for k, v in groups.items()}
    comps = sorted({k[0] for k in groups})
    comparisons = []
    for c in comps:
        for name, ga, gb in PAIRS:
            ka, kb = (c,) + ga, (c,) + gb
            if ka in stats and kb in stats:
                ra = {r["seed"]: r for r in groups[ka]}
                rb = {r["seed"]: r for r in groups[kb]}
                cmp = compare(stats[ka], stats[kb], ra, rb)
                cmp.update(composition=c, name=name, a=LABEL.get(ga, "/".join(ga)), b=LABEL.get(gb, "/".join(gb)))
                comparisons.append(cmp)

    # ---- the report -------------------------------------------------------------
    L = []
    L.append("# study_q: the flow rate of grainflow against LAMMPS (%s)" % os.path.abspath(a.out))
    L.append("")
    L.append("Q: discharged mass per time unit over each run's steady window (warm-up .. end); error: the larger of "
             "the spread between the seeds' runs (std / sqrt(n)) and the runs' block errors of %g-unit blocks "
             "combined (benchmarks/lammps/study_q.py). F = (e_seeds / e_blocks)^2." % a.block)
    L.append("")
    L.append("| composition | code | runs (seeds) | window | Q | error | rel. | e_seeds | e_blocks | F | Q per run |")
    L.append("|---|---|---|---|---:|---:|---:|---:|---:|---:|---|")
    for k in sorted(stats):
        s = stats[k]
        g = groups[k][0]
        L.append("| %s | %s | %d (%s) | %s .. %s | %s | %s%s | %s | %s | %s | %s | %s |" % (
            k[0], LABEL.get(k[1:], "/".join(k[1:])), s["n"], ",".join(str(x) for x in s["seeds"]),
            fmt(g["window"][0]), fmt(g["window"][1]), fmt(s["Q"], 4), fmt(s["error"], 2),
            " (one run: block error only)" if s["single_run"] else "", fmt(s["relative_error"], 2),
            fmt(s["e_seeds"], 2), fmt(s["e_blocks"], 2), fmt(s["F"], 2),
            ", ".join(fmt(q, 4) for q in s["Q_runs"])))
    L.append("")
    if any(len(s["Q_kind"]) > 1 for s in stats.values()):
        L.append("Per kind (mass rate of each kind over the steady window, mean over runs +- std / sqrt(n)):")
        L.append("")
        L.append("| composition | code | kind | Q | error |")
        L.append("|---|---|---|---:|---:|")
        for k in sorted(stats):
            for kind, v in stats[k]["Q_kind"].items():
                L.append("| %s | %s | %s | %s | %s |" % (k[0], LABEL.get(k[1:], "/".join(k[1:])), kind,
                                                       fmt(v["Q"], 4), fmt(v["error"], 2)))
        L.append("")
    if comparisons:
        L.append("Comparisons (a - b; z = difference / combined error; paired: per-seed differences on the same beds):")
        L.append("")
        L.append("| composition | a - b | Q a | Q b | b / a | a - b | error | z | paired a - b | paired error | paired z | t95 |")
        L.append("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for c in comparisons:
            p = c.get("paired", {})
            L.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                c["composition"], c["name"], fmt(c["Q_a"], 4), fmt(c["Q_b"], 4), fmt(c["ratio_b_over_a"], 4),
                fmt(c["difference"], 3), fmt(c["error"], 2), fmt(c["z"], 2), fmt(p.get("difference"), 3),
                fmt(p.get("error"), 2), fmt(p.get("z"), 2), fmt(p.get("t95"), 3)))
        L.append("")
    L.append("Transient: Q in windows of %g time units from the opening (mean over the runs +- std / sqrt(n)):" % a.window)
    L.append("")
    nw = max((len(s["transient"]) for s in stats.values()), default=0)
    L.append("| composition | code | " + " | ".join("%g..%g" % (w * a.window, (w + 1) * a.window) for w in range(nw)) + " |")
    L.append("|---|---|" + "---:|" * nw)
    for k in sorted(stats):
        cells = []
        for w in range(nw):
            tr = stats[k]["transient"]
            if w < len(tr):
                cells.append(fmt(tr[w]["Q"], 3) + ("" if tr[w]["error"] is None else " +- " + fmt(tr[w]["error"], 2)))
            else:
                cells.append("")
        L.append("| %s | %s | %s |" % (k[0], LABEL.get(k[1:], "/".join(k[1:])), " | ".join(cells)))
    L.append("")
    beds = {}
    for r in sorted(runs, key=lambda r: r["name"]):
        if isinstance(r.get("bed"), dict) and "height" in r["bed"]:
            beds.setdefault(r["bed_data"], (r["bed"], []))[1].append(r["name"])
    if beds:
        L.append("Beds (the runs' starting beds; band 0.2 H .. 0.8 H):")
        L.append("")
        L.append("| bed | runs | bodies | height H | area fraction | <cos 2 theta> of the dumbbells | dumbbells in band |")
        L.append("|---|---|---:|---:|---:|---:|---:|")
        for path in sorted(beds, key=lambda p: beds[p][1][0]):
            b, names = beds[path]
            L.append("| %s | %s | %d | %s | %s | %s | %d |" % (
                os.path.relpath(path, a.out) if os.path.isabs(path) else path, ", ".join(names), b["bodies"],
                fmt(b["height"], 5), fmt(b["area_fraction"], 4), fmt(b["nematic_cos2theta"], 3),
                b["dumbbells_in_band"]))
        L.append("")
    fits = [r for r in runs if r.get("Q_grainflow_fit")]
    if fits:
        L.append("grainflow's own fit over the same window (summary.json: FlowRate's slope, block error, drift and trend "
                 "flags) beside this script's count: " + "; ".join(
                     "%s %s +- %s%s%s (count %s)" % (r["name"], fmt(r["Q_grainflow_fit"].get("Q"), 4),
                                                   fmt(r["Q_grainflow_fit"].get("block_error"), 2),
                                                   ", drift" if r["Q_grainflow_fit"].get("drift") else "",
                                                   ", trend" if (r["Q_grainflow_fit"].get("trend") or {}).get("trend") else "",
                                                   fmt(r["Q"], 4)) for r in sorted(fits, key=lambda r: r["name"])))
        L.append("")
    cpu = [r for r in runs if r.get("cpu_seconds")]
    if cpu:
        L.append("CPU: " + ", ".join("%s %.0f s%s" % (r["name"], r["cpu_seconds"],
                                                     " (%.3g body-steps/s)" % r["body_steps_per_cpu_second"]
                                                     if r.get("body_steps_per_cpu_second") else "") for r in sorted(cpu, key=lambda r: r["name"])))
        L.append("")
    if missing:
        L.append("Missing (no result.json yet): " + ", ".join(missing))
        L.append("")
    md = "\n".join(L)

    def clean(x):
        if isinstance(x, float) and (math.isnan(x) or math.isinf(x)):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    out = {"block": a.block, "window": a.window, "runs": runs, "missing": missing,
           "groups": [dict(composition=k[0], code=k[1], variant=k[2], label=LABEL.get(k[1:]), **v) for k, v in sorted(stats.items())],
           "comparisons": comparisons}
    jp = a.json or os.path.join(a.out, "study_q.json")
    mp = a.md or os.path.join(a.out, "study_q.md")
    with open(jp + ".next", "w") as f:
        json.dump(clean(out), f, indent=1)
        f.write("\n")
    os.replace(jp + ".next", jp)
    with open(mp + ".next", "w") as f:
        f.write(md + "\n")
    os.replace(mp + ".next", mp)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
