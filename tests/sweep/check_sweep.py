#!/usr/bin/env python3
"""The sweep tools end to end on two tiny sweeps (docs/sweeps.md):

  grainflow sweep   -> scenes, manifest (one settle per bed, then the runs), slurm.sh
  parallel -j 2     -> every step of both manifests
  grainflow collect -> results.csv and fits.json, checked against the same
                       fits done here by other means (closed-form weighted
                       least squares, a golden-section search for the collapse)
then what must not pass: bad grid points (nothing written, exit 2), another
sweep into the same folder, and collect's states for a missing, failed,
foreign-scene and foreign-git run, which leave the fits.

Usage: check_sweep.py GRAINFLOW SOURCE_DIR WORK_DIR
"""
import csv
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys

GF, SRC, WORK = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(args, **kw):
    return subprocess.run(args, cwd=WORK, capture_output=True, text=True, **kw)


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


if not shutil.which("parallel"):
    sys.exit("check_sweep: GNU parallel is not installed (Debian: apt-get install -y parallel)")
shutil.rmtree(WORK, ignore_errors=True)
WORK.mkdir(parents=True)
lat_file, two_file = SRC / "tiny_lateral.sweep.json", SRC / "tiny_two.sweep.json"

# --- sweep -------------------------------------------------------------------
for f, d in ((lat_file, "lat"), (two_file, "two")):
    p = run([GF, "sweep", str(f), "--out", d, "--threads", "1"])
    check(p.returncode == 0, f"sweep {f.name}: exit {p.returncode}: {p.stderr}")
lat_names = sorted(x.stem for x in (WORK / "lat/scenes").glob("*.json"))
# 4 widths x 3 fractions; 7.5 written as 7.5, 11 as 11 (not 1.1e+01), X_db with the axis' %.2f
check(len(lat_names) == 12, f"12 lateral scenes, got {len(lat_names)}")
check("tiny_lateral_W7.5_xdb0.50" in lat_names and "tiny_lateral_W11_xdb1.00" in lat_names, f"point names {lat_names}")
s = json.loads((WORK / "lat/scenes/tiny_lateral_W11_xdb0.00.json").read_text())
check(s["geometry"]["W"] == 11 and s["particles"]["X_db"] == 0 and s["particles"]["seed"] == 3,
      "the grid values and the where-rule's seed in the point's scene")
man = (WORK / "lat/manifest.txt").read_text().splitlines()
# one bed per X_db (W does not change the bed), made before any run
check([l.split()[1] for l in man] == ["settle"] * 3 + ["run"] * 12, "lateral manifest: 3 settles then 12 runs")
check(all("--continue" in l for l in man[3:]), "every run step resumes or skips (--continue)")
slurm = (WORK / "lat/slurm.sh").read_text()
check("--array=1-3 " in slurm and "--array=1-12 " in slurm and "--dependency=afterok:" in slurm,
      "slurm.sh: a 3-task bed array, then a 12-task run array after it")
check(os.access(WORK / "lat/slurm.sh", os.X_OK), "slurm.sh is executable")

# the shipped study sweeps expand to exactly the 55 shipped study scenes
study = SRC.parent.parent / "scenes" / "study"
for f in ("lateral", "two_orifices"):
    p = run([GF, "sweep", str(study / f"{f}.sweep.json"), "--out", f"study_{f}"])
    check(p.returncode == 0, f"sweep {f}.sweep.json: exit {p.returncode}: {p.stderr}")
    made = sorted((WORK / f"study_{f}/scenes").glob("*.json"))
    shipped = sorted(x for x in study.glob(f"{f}_*.json"))
    check([x.name for x in made] == [x.name for x in shipped], f"{f}: the same {len(shipped)} scene names")
    for a in made:
        b = study / a.name
        check(b.exists() and json.loads(a.read_text()) == json.loads(b.read_text()), f"{a.name}: the sweep's scene is the shipped one")
    check(len(made) == (25 if f == "lateral" else 30), f"{f}: {len(made)} points")

# --- the manifests under GNU parallel ---------------------------------------------
for d in ("two", "lat"):
    p = run(["parallel", "-j", "2", "--joblog", f"{d}/joblog"], input=(WORK / d / "manifest.txt").read_text())
    check(p.returncode == 0, f"parallel on {d}: exit {p.returncode}: {p.stderr[-2000:]}")
summary_before = (WORK / "lat/runs/tiny_lateral_W9_xdb0.50/summary.json").read_bytes()
# a second pass skips every complete run and changes nothing
p = run(["parallel", "-j", "2"], input=(WORK / "lat/manifest.txt").read_text())
check(p.returncode == 0, "the manifest run again")
check((WORK / "lat/runs/tiny_lateral_W9_xdb0.50/summary.json").read_bytes() == summary_before,
      "a complete run is skipped, its summary untouched")
check("is complete: skipped" in (WORK / "lat/logs/tiny_lateral_W9_xdb0.50.log").read_text(), "the skip is logged")

# --- collect -------------------------------------------------------------------
p = run([GF, "collect", "lat", "two", "--out", "res"])
check(p.returncode == 0, f"collect: exit {p.returncode}: {p.stderr}")
rows = list(csv.DictReader(open(WORK / "res/results.csv")))
check(len(rows) == 20 and all(r["state"] == "complete" for r in rows), f"20 complete rows, got {[r['state'] for r in rows]}")
fits = json.loads((WORK / "res/fits.json").read_text())


def wls_line(x, y, s):
    """Closed-form weighted straight line y = p0 + p1 x: (p0, p1), cov, chi2."""
    w = [1 / e ** 2 for e in s]
    S, Sx, Sy = sum(w), sum(wi * xi for wi, xi in zip(w, x)), sum(wi * yi for wi, yi in zip(w, y))
    Sxx = sum(wi * xi * xi for wi, xi in zip(w, x))
    Sxy = sum(wi * xi * yi for wi, xi, yi in zip(w, x, y))
    D = S * Sxx - Sx * Sx
    p0, p1 = (Sxx * Sy - Sx * Sxy) / D, (S * Sxy - Sx * Sy) / D
    cov = ((Sxx / D, -Sx / D), (-Sx / D, S / D))
    chi2 = sum(wi * (yi - p0 - p1 * xi) ** 2 for wi, xi, yi in zip(w, x, y))
    return p0, p1, cov, chi2


def f(r, k):
    return float(r[k])


lat = [r for r in rows if r["silo"] == "lateral"]
# results.csv prints 10 significant digits: the fits from it agree with
# collect's (full precision) to about 1e-9 relative; 1e-7 leaves room for the
# error propagation's cancellations
TOL = 1e-7
for law in fits["power_law_in_W"]:
    pts = [r for r in lat if f(r, "X_db") == law["X_db"]]
    x = [math.log(f(r, "W")) for r in pts]
    y = [math.log(f(r, "Q")) for r in pts]
    e = [f(r, "Q_err") / f(r, "Q") for r in pts]
    p0, p1, cov, chi2 = wls_line(x, y, e)
    check(rel(law["n"]["value"], p1) < TOL, f"n at X_db {law['X_db']}: {law['n']['value']} vs {p1}")
    check(rel(law["n"]["error"], math.sqrt(cov[1][1])) < TOL, f"n's error at X_db {law['X_db']}")
    check(rel(law["chi2"], chi2) < 1e-6, f"chi2 of the power law at X_db {law['X_db']}")
    check(law["points"] == 4 and law["dof"] == 2, "4 points, 2 degrees of freedom")
bev = fits["beverloo_discs"]
pts = [r for r in lat if f(r, "X_db") == 0]
q = [f(r, "Q") for r in pts]
p0, p1, cov, _ = wls_line([f(r, "W") for r in pts], [v ** (2 / 3) for v in q],
                          [(2 / 3) * v ** (-1 / 3) * f(r, "Q_err") for v, r in zip(q, pts)])
check(rel(bev["k"]["value"], -p0 / p1) < TOL, f"Beverloo k: {bev['k']['value']} vs {-p0 / p1}")
for law in fits["linear_in_X_db"]:
    pts = [r for r in lat if f(r, "W") == law["W"]]
    p0, p1, cov, _ = wls_line([f(r, "X_db") for r in pts], [f(r, "Q") for r in pts], [f(r, "Q_err") for r in pts])
    check(rel(law["a"]["value"], -p1 / p0) < TOL, f"a at W {law['W']}: {law['a']['value']} vs {-p1 / p0}")

# the collapse: chi2(b, c) minimised by nested golden-section searches (a
# different method from collect's Gauss-Newton); both find the same minimum
two = [r for r in rows if r["silo"] == "base_orifices"]
q0 = {f(r, "X_db"): r for r in two if f(r, "L") == 0}
pts = []
for r in two:
    if f(r, "L") > 0:
        z = q0[f(r, "X_db")]
        y = f(r, "Q") / f(z, "Q")
        pts.append((f(r, "X_db"), f(r, "L"), y, y * math.hypot(f(r, "Q_err") / f(r, "Q"), f(z, "Q_err") / f(z, "Q"))))


def chi2_bc(b, c):
    return sum(((y - math.exp(-b * (1 + X) * L ** c)) / s) ** 2 for X, L, y, s in pts)


def golden(fun, lo, hi, it=200):
    g = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    for _ in range(it):
        c1, c2 = b - g * (b - a), a + g * (b - a)
        if fun(c1) < fun(c2):
            b = c2
        else:
            a = c1
    return (a + b) / 2


col = fits["two_orifice_collapse"]
bc = col["b"]["value"]
c_best = golden(lambda c: chi2_bc(golden(lambda b: chi2_bc(b, c), 1e-6, 50), c), -3, 3, 120)
b_best = golden(lambda b: chi2_bc(b, c_best), 1e-6, 50)
# the golden sections stop at about 1e-6 of their brackets: compare chi2 (flat
# at the minimum, so to 1e-6 relative) and the parameters to 1e-4
check(rel(col["chi2"], chi2_bc(b_best, c_best)) < 1e-6, f"collapse chi2 {col['chi2']} vs {chi2_bc(b_best, c_best)}")
check(rel(bc, b_best) < 1e-4 and abs(col["c"]["value"] - c_best) < 1e-4,
      f"collapse (b, c) = ({bc}, {col['c']['value']}) vs ({b_best}, {c_best})")
check(len(col["points"]) == 6, "6 collapse points (L > 0 at two X_db)")

# --- restored from the kept files: the same rows, no bed made again ------------------
p = run([GF, "sweep", str(lat_file), "--out", "lat_restored"])
check(p.returncode == 0, "sweep into a fresh folder")
p = subprocess.run([str(SRC.parent.parent / "scripts" / "restore_runs.sh"), "res/tiny_lateral", "lat_restored"],
                   cwd=WORK, capture_output=True, text=True)
check(p.returncode == 0 and "12 runs restored" in p.stdout, f"restore_runs: {p.returncode} {p.stdout} {p.stderr}")
p = run([GF, "sweep", str(lat_file), "--out", "lat_restored"])  # again, now that the runs are there
man = (WORK / "lat_restored/manifest.txt").read_text().splitlines()
check([l.split()[1] for l in man] == ["run"] * 12, "every run restored: no settle step left in the manifest")
p = run(["parallel", "-j", "2"], input="\n".join(man) + "\n")
check(p.returncode == 0, "the restored sweep's manifest")
p = run([GF, "collect", "lat_restored", "--out", "res_restored"])
a = {r["name"]: r for r in csv.DictReader(open(WORK / "res/results.csv")) if r["sweep"] == "tiny_lateral"}
b = {r["name"]: r for r in csv.DictReader(open(WORK / "res_restored/results.csv"))}
check(a == b, "a restored sweep collects to the same rows, every column")

# --- bad input ------------------------------------------------------------------
def bad_sweep(edit, out, expect, base=lat_file):
    sw = json.loads(base.read_text())
    edit(sw)
    (WORK / "bad.sweep.json").write_text(json.dumps(sw))
    p = run([GF, "sweep", "bad.sweep.json", "--out", out])
    check(p.returncode == 2, f"bad sweep ({expect}): exit {p.returncode}")
    check(all(e in p.stderr for e in expect), f"bad sweep: '{expect}' in {p.stderr!r}")
    check(not (WORK / out).exists(), f"bad sweep ({expect}): nothing written")


bad_sweep(lambda s: s["grid"][1].update(values=[0, 0.5, 1.2]), "b1", ["tiny_lateral_W6_xdb1.20", "X_db", "1.2"])
# two orifices of 20 in a base 32 wide
bad_sweep(lambda s: s["scene"]["geometry"].update(W=20), "b2", ["tiny_two_L0_xdb0.00", "W"], two_file)
bad_sweep(lambda s: s["grid"][0].update(key="geometry.Wx"), "b3", ["Wx"])
bad_sweep(lambda s: s.update(colour="red"), "b4", ["colour"])
bad_sweep(lambda s: s["grid"][1].update(format="%.0f"), "b5", ["two points have this name"])
# another sweep into a folder that holds this one's scenes
sw = json.loads(lat_file.read_text())
sw["scene"]["particles"]["seed"] = 9
(WORK / "other.sweep.json").write_text(json.dumps(sw))
p = run([GF, "sweep", "other.sweep.json", "--out", "lat"])
check(p.returncode == 2 and "holds another scene" in p.stderr, f"another sweep into lat: {p.returncode} {p.stderr}")

# --- collect's states ---------------------------------------------------------------
shutil.copytree(WORK / "lat", WORK / "lat2")
shutil.rmtree(WORK / "lat2/runs/tiny_lateral_W6_xdb0.50")                       # missing
sm = WORK / "lat2/runs/tiny_lateral_W7.5_xdb0.50/summary.json"                   # failed
j = json.loads(sm.read_text())
j["complete"] = False
sm.write_text(json.dumps(j))
(WORK / "lat2/logs/tiny_lateral_W7.5_xdb0.50.status").write_text("1\n")
sc = WORK / "lat2/runs/tiny_lateral_W9_xdb0.50/scene.json"                       # foreign scene
j = json.loads(sc.read_text())
j["particles"]["seed"] = 7
sc.write_text(json.dumps(j))
sm = WORK / "lat2/runs/tiny_lateral_W11_xdb0.50/summary.json"                    # foreign git
j = json.loads(sm.read_text())
j["grainflow"]["git"] = "0123456789ab"
sm.write_text(json.dumps(j))
p = run([GF, "collect", "lat2", "--out", "res2"])
check(p.returncode == 0, "collect with missing and failed runs still writes its table")
st = {r["name"]: (r["state"], r["note"]) for r in csv.DictReader(open(WORK / "res2/results.csv"))}
check(st["tiny_lateral_W6_xdb0.50"][0] == "missing", f"missing: {st['tiny_lateral_W6_xdb0.50']}")
check(st["tiny_lateral_W7.5_xdb0.50"][0] == "failed" and "exit status 1" in st["tiny_lateral_W7.5_xdb0.50"][1],
      f"failed: {st['tiny_lateral_W7.5_xdb0.50']}")
check(st["tiny_lateral_W9_xdb0.50"][0] == "foreign" and "seed" in st["tiny_lateral_W9_xdb0.50"][1],
      f"foreign scene: {st['tiny_lateral_W9_xdb0.50']}")
check(st["tiny_lateral_W11_xdb0.50"][0] == "foreign" and "0123456789ab" in st["tiny_lateral_W11_xdb0.50"][1],
      f"foreign git: {st['tiny_lateral_W11_xdb0.50']}")
check(len(st) == 12, "every point has its row, whatever its state")
f2 = json.loads((WORK / "res2/fits.json").read_text())
n05 = [l for l in f2["power_law_in_W"] if l["X_db"] == 0.5]
check(not n05, "X_db = 0.5 keeps no complete run: no power-law fit there")
check(f2["runs"] == {"complete": 8, "failed": 1, "foreign": 2, "missing": 1}, f"the states counted: {f2['runs']}")
report = (WORK / "res2/collect.txt").read_text()
check("tiny_lateral_W6_xdb0.50: missing" in report and "tiny_lateral_W7.5_xdb0.50: failed" in report,
      "collect's report names the missing and the failed run")

# --- one bed, two processes -----------------------------------------------------------------
scene = WORK / "lat/scenes/tiny_lateral_W6_xdb0.50.json"
j = json.loads(scene.read_text())
j["phases"]["settle"]["cache"] = "beds2"
(WORK / "locked.json").write_text(json.dumps(j))
a = subprocess.Popen([GF, "settle", "locked.json"], cwd=WORK, stderr=subprocess.PIPE, text=True)
b = subprocess.Popen([GF, "settle", "locked.json"], cwd=WORK, stderr=subprocess.PIPE, text=True)
ea, eb = a.communicate()[1], b.communicate()[1]
check(a.returncode == 0 and b.returncode == 0, "two settles of one bed both succeed")
made = ("settled in" in ea) + ("settled in" in eb)
check(made == 1, f"exactly one of two processes makes the bed, got {made}")
check(len(list((WORK / "beds2").glob("*.ckpt"))) == 1 and not list((WORK / "beds2").glob("*.lock")),
      "one bed, no lock left")

print(f"check_sweep: {len(failures)} failures")
sys.exit(1 if failures else 0)
