#!/usr/bin/env python3
"""The reduced sweep (label long, under 20 minutes on 2 cores): the study's
three main trends, at a small scale, through the same tools as the study's
sweep (grainflow sweep, the manifests under GNU parallel, grainflow collect):

  Q falls with X_db at every W:    Q(X_db = 0.5) < Q(X_db = 0)
  Q grows with W at every X_db:    Q(W = 24) > Q(W = 16)
  Q/Q0 falls with L at every X_db: Q(L = 16) < Q(L = 0)

each by more than 2 combined block errors (a 2-sigma margin: these are
differences of 20 % or more at this scale, so a failure is a broken trend,
not noise), and first that no run clogged (Q above 10 block errors): a
clogged run would pass "falls" for the wrong reason.

Usage: check_reduced.py GRAINFLOW SOURCE_DIR WORK_DIR
"""
import csv
import math
import pathlib
import shutil
import subprocess
import sys
import time

GF, SRC, WORK = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
if not shutil.which("parallel"):
    sys.exit("check_reduced: GNU parallel is not installed (Debian: apt-get install -y parallel)")
shutil.rmtree(WORK, ignore_errors=True)
WORK.mkdir(parents=True)
t0 = time.time()
for name in ("reduced_lateral", "reduced_two"):
    subprocess.run([GF, "sweep", str(SRC / f"{name}.sweep.json"), "--out", name], cwd=WORK, check=True)
    subprocess.run(["parallel", "-j", "2", "--joblog", f"{name}/joblog"], cwd=WORK, check=True,
                   input=(WORK / name / "manifest.txt").read_text(), text=True)
subprocess.run([GF, "collect", "reduced_lateral", "reduced_two", "--out", "res"], cwd=WORK, check=True)
rows = list(csv.DictReader(open(WORK / "res/results.csv")))
print(f"check_reduced: {len(rows)} runs in {time.time() - t0:.0f} s")
failures = []
states = [r["state"] for r in rows]
if states != ["complete"] * 12:
    failures.append(f"12 complete runs, got {states}")
Q = {(r["sweep"], float(r["W"]), float(r["L"] or "nan"), float(r["X_db"])): (float(r["Q"]), float(r["Q_err"])) for r in rows}


def less(a, b, what):
    (qa, ea), (qb, eb) = a, b
    margin = (qb - qa) / math.hypot(ea, eb)
    print(f"  {what}: {qa:.2f} +- {ea:.2f} < {qb:.2f} +- {eb:.2f} ({margin:.1f} sigma)")
    if not margin > 2:
        failures.append(what)


for key, (q, e) in Q.items():
    print(f"  {key}: Q = {q:.2f} +- {e:.2f}")
    if not q > 10 * e:
        failures.append(f"{key} clogged or barely flowed: Q = {q:.3g} +- {e:.2g}")
lat = {(W, X): v for (s, W, L, X), v in Q.items() if s == "reduced_lateral"}
two = {(L, X): v for (s, W, L, X), v in Q.items() if s == "reduced_two"}
for W in (16, 20, 24):
    less(lat[(W, 0.5)], lat[(W, 0.0)], f"Q falls with X_db at W = {W}")
for X in (0.0, 0.5):
    less(lat[(16, X)], lat[(24, X)], f"Q grows with W at X_db = {X}")
for X in (0.0, 0.5):
    less(two[(16, X)], two[(0, X)], f"Q/Q0 falls with L at X_db = {X}")
print(f"check_reduced: {len(failures)} failures: {failures}")
sys.exit(1 if failures else 0)
