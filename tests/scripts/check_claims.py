#!/usr/bin/env python3
"""scripts/claims.py's verdict rules on synthetic results whose verdicts are
known by construction (docs/reproduction.md, "The claims"):

- Q falling with X_db by 10 errors a step at every W: "agree"; the same with
  one W rising: "disagree"; flat within the errors: "inconclusive";
- a fitted n equal to the study's: "agree"; 5 errors off: "disagree";
- a missing run leaves a claim "pending" or "(so far)", never "agree";
- --update replaces exactly the marked blocks and is idempotent.

Usage: check_claims.py CLAIMS_PY WORK_DIR
"""
import csv
import importlib.util
import json
import pathlib
import shutil
import sys

spec = importlib.util.spec_from_file_location("claims", sys.argv[1])
claims = importlib.util.module_from_spec(spec)
spec.loader.exec_module(claims)
WORK = pathlib.Path(sys.argv[2])
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def rows_for(q_of, widths=(25, 30), xdbs=(0, 0.25, 0.5, 0.75, 1), err=1.0, skip=()):
    rows = []
    for W in widths:
        for X in xdbs:
            name = f"lateral_W{W}_xdb{X:.2f}"
            state = "missing" if name in skip else "complete"
            r = {"sweep": "lateral", "name": name, "state": state, "note": "", "silo": "lateral", "W": str(W), "L": "",
                 "X_db": str(X)}
            if state == "complete":
                r.update(Q=str(q_of(W, X)), Q_err=str(err))
            rows.append(r)
    return rows


def verdict(rows, fits, text):
    for section, claim, test, ours, v, why in claims.claims(rows, fits):
        if claim.startswith(text):
            return v
    raise KeyError(text)


# Q falls by 10 errors a step of X_db at both widths: agree
falling = rows_for(lambda W, X: 100 - 40 * X)
check(verdict(falling, {}, "Q decreases with X_db") == "agree", "a clear fall agrees")
# one width rising by as much: disagree, whatever the other says
mixed = rows_for(lambda W, X: 100 - 40 * X if W == 25 else 100 + 40 * X)
check(verdict(mixed, {}, "Q decreases with X_db") == "disagree", "a clear rise at one W disagrees")
# flat within the errors (slope 0.5 against an error near 0.6 x 1): inconclusive
flat = rows_for(lambda W, X: 100 + 0.5 * X)
check(verdict(flat, {}, "Q decreases with X_db") == "inconclusive", "a flat Q is inconclusive")
# a missing run: the width keeps its points (4 of 5) and the claim still agrees on the data it has
part = rows_for(lambda W, X: 100 - 40 * X, skip={"lateral_W30_xdb1.00"})
check(verdict(part, {}, "Q decreases with X_db") == "agree", "four fractions of a width still give a slope")
# the slope against its hand-computed value: equal errors, x = 0 .. 1 by 0.25: slope -40 exactly
s = claims.slope([0, 0.25, 0.5, 0.75, 1], [100, 90, 80, 70, 60], [1] * 5)
check(abs(s[0] + 40) < 1e-12 and abs(s[1] - 1 / 0.625 ** 0.5) < 1e-12, f"slope and error {s}")

# values: n equal to the study's; 5 errors off
fits = {"power_law_in_W": [{"X_db": 0.5, "n": {"value": 1.75, "error": 0.05}, "n_study": 1.75, "chi2_per_dof": 0.8},
                           {"X_db": 1.0, "n": {"value": 2.25, "error": 0.05}, "n_study": 2.0, "chi2_per_dof": 0.8}]}
check(verdict(falling, fits, "Q ∝ (W/d)^(1.5") == "disagree", "one X_db 5 sigma off disagrees")
fits["power_law_in_W"][1]["n"]["value"] = 2.02
check(verdict(falling, fits, "Q ∝ (W/d)^(1.5") == "agree (so far)", "2 of 5 fractions agreeing is 'so far', not 'agree'")
# the error widened by sqrt(chi2/dof): 5 sigma with chi2/dof = 9 becomes 1.7 sigma; a fit with
# chi2/dof > 3 does not describe its points: inconclusive
fits["power_law_in_W"][1].update(n={"value": 2.25, "error": 0.05}, chi2_per_dof=9.0)
check(verdict(falling, fits, "Q ∝ (W/d)^(1.5") == "inconclusive", "a poor fit is inconclusive, not agree")

# --update: the marked blocks replaced, the rest kept, twice the same
shutil.rmtree(WORK, ignore_errors=True)
WORK.mkdir(parents=True)
res = WORK / "res"
res.mkdir()
with open(res / "results.csv", "w", newline="") as f:
    keys = sorted({k for r in falling for k in r})
    w = csv.DictWriter(f, fieldnames=keys)
    w.writeheader()
    w.writerows(falling)
(res / "fits.json").write_text(json.dumps({}))
doc = WORK / "doc.md"
doc.write_text("before\n<!-- runs:begin -->\n<!-- runs:end -->\nmiddle\n<!-- claims:begin -->\nold\n<!-- claims:end -->\nafter\n")
sys.argv = ["claims.py", str(res), "--update", str(doc)]
claims.main()
once = doc.read_text()
claims.main()
check(doc.read_text() == once, "--update twice gives the same file")
check(once.startswith("before\n<!-- runs:begin -->\n| run |") and "\nmiddle\n" in once and once.endswith("<!-- claims:end -->\nafter\n"),
      "the text outside the blocks is kept")
check("old" not in once and "lateral_W25_xdb0.50" in once, "the blocks hold the new tables")

print(f"check_claims: {len(failures)} failures")
sys.exit(1 if failures else 0)
