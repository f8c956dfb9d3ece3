#!/usr/bin/env python3
"""Test of scripts/fabric.py on a run folder whose fabric is known.

A side-wall silo (half_width 10, W = 2, bottom 0, orifice on the right),
dt = 1e-3, two dumps (steps 0 and 1000: t = 0 and 1) and a discharge.csv:

  - four dumbbells (circles of radius 0.5, one apart, area pi/2 each) in the
    orifice square x in [6, 10], y in [0, 4], their axes at 0, 0, 90 and 45
    degrees: cos 2 phi = 1, 1, -1, 0, mean 0.25; |<exp 2 i phi>| =
    |(1 + 1 - 1 + i) / 4| = sqrt 2 / 4; phi = 4 (pi/2) / 16 = pi/8. The body
    at 90 degrees is listed with its upper circle first, so an axis taken
    with its sign (or from the dump's theta column, set to nonsense here)
    would not give -1 (cos 2 phi is blind to the sign; the test guards the
    pairing of the circles by mol);
  - at t = 1 the 45-degree body turns to 0 degrees: mean cos 2 = 0.5;
  - two discs (radius 0.5 sqrt 2, area pi/2) at y = 10, and one at y = 20:
    every other circle lies below 20, so H = 20 (the 99 % height of 11
    circles is the highest) and the band is 4 <= y <= 16, 20 wide: phi =
    2 (pi/2) / 240; no dumbbell there, so cos2 and S2 are empty;
  - events: body 1 at t = 0.2 and body 5 at t = 0.5 (mass pi/2 each), body 2
    at t = 1.5, body 3 at t = 2.5: Q over [0, 1) = pi, over [1, 2) = pi/2;
    at t = 1 bodies 1 and 5 have left once: the orifice's fresh fraction is
    1/4 (body 1 is there), the band's 1/2 (body 5 is one of its two discs).
The numbers are exact up to the 6-digit dump text: tolerance 1e-9 on the
quantities built from exactly representable inputs, 1e-6 elsewhere.
--report on a kept folder holding that run's rows as <sweep>/<run>/fabric.json:
Q over t < 10 is the mean of pi and pi/2 (2.4 to one decimal), nothing after
10, the band's phi pi/240 = 0.013, the orifice's pi/8 = 0.393, and --update
replaces exactly the marked block of a document.
Bad input: a dump without its mol column, a missing scene.json and
--window 0 each fail with exit status 1, 1 and 2, naming the file or option.
"""

import json
import math
import os
import pathlib
import shutil
import subprocess
import sys

SCRIPT, OUT = sys.argv[1], pathlib.Path(sys.argv[2])
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)
    return cond


def near(a, b, tol, what):
    ok = a is not None and abs(a - b) <= tol
    check(ok, f"{what}: {a} against {b} (tolerance {tol})")


def dumbbell(mol, x, y, deg, first_upper=False):
    c, s = 0.5 * math.cos(math.radians(deg)), 0.5 * math.sin(math.radians(deg))
    a, b = (x - c, y - s), (x + c, y + s)
    if first_upper:
        a, b = b, a
    return [(mol, 2, a[0], a[1], 0.5), (mol, 2, b[0], b[1], 0.5)]


def write_dump(path, step, circles):
    lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", str(len(circles)),
             "ITEM: BOX BOUNDS ff ff pp", "-10 10", "0 30", "-0.5 0.5",
             "ITEM: ATOMS id mol type x y z radius vx vy omegaz theta speed"]
    for i, (mol, typ, x, y, r) in enumerate(circles):
        lines.append(f"{i + 1} {mol} {typ} {x!r} {y!r} 0 {r!r} 0 0 0 7.5 0")
    path.write_text("\n".join(lines) + "\n")


def make_run(d):
    if d.exists():
        shutil.rmtree(d)
    (d / "dumps").mkdir(parents=True)
    (d / "scene.json").write_text(json.dumps({"dt": 1e-3, "geometry": {
        "silo": "lateral", "half_width": 10, "W": 2, "bottom": 0, "side": "right"}}))
    rd = 0.5 * math.sqrt(2)
    discs = [(5, 1, -5.0, 10.0, rd), (6, 1, 0.0, 10.0, rd), (7, 1, -8.0, 20.0, rd)]
    for step, last in ((0, 45), (1000, 0)):
        circles = (dumbbell(1, 7, 1, 0) + dumbbell(2, 9, 1, 0) + dumbbell(3, 7, 3, 90, first_upper=True)
                   + dumbbell(4, 9, 3, last) + discs)
        write_dump(d / "dumps" / f"dump.{step}.lammpstrj", step, circles)
    m = math.pi / 2
    ev = ["time,body,kind,mass,orifice,x,y,vx,vy"] + [
        f"{t},{b},k,{m!r},0,10,1,1,0" for t, b in ((0.2, 1), (0.5, 5), (1.5, 2), (2.5, 3))]
    (d / "discharge.csv").write_text("\n".join(ev) + "\n")


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True, text=True, timeout=60)


def main():
    d = OUT / "run"
    make_run(d)
    p = run(d, "--json", OUT / "fabric.json")
    if not check(p.returncode == 0, f"fabric.py exit {p.returncode}: {p.stderr}"):
        return 1
    rows = json.loads((OUT / "fabric.json").read_text())["rows"]
    check(len(rows) == 2, f"two rows, got {len(rows)}")
    r0, r1 = rows
    near(r0["t"], 0.0, 1e-12, "t of the first dump")
    near(r1["t"], 1.0, 1e-12, "t of the second dump (step 1000 x dt 1e-3)")
    near(r0["Q"], math.pi, 1e-9, "Q over [0, 1)")
    near(r1["Q"], math.pi / 2, 1e-9, "Q over [1, 2)")
    near(r0["H"], 20.0, 1e-9, "H")
    o0, o1, b0, b1 = r0["orifice"], r1["orifice"], r0["band"], r1["band"]
    check(o0["bodies"] == 4, f"four bodies in the orifice square, got {o0['bodies']}")
    near(o0["phi"], math.pi / 8, 1e-9, "orifice phi")
    near(o0["cos2"], 0.25, 1e-9, "orifice cos2 at t = 0")
    near(o0["S2"], math.sqrt(2) / 4, 1e-9, "orifice S2 at t = 0")
    near(o1["cos2"], 0.5, 1e-9, "orifice cos2 at t = 1")
    near(o0["fresh"], 0.0, 0, "orifice fresh at t = 0")
    near(o1["fresh"], 0.25, 1e-12, "orifice fresh at t = 1")
    check(b0["bodies"] == 2, f"two bodies in the band, got {b0['bodies']}")
    near(b0["phi"], math.pi / 240, 1e-9, "band phi")
    check(b0["cos2"] is None and b0["S2"] is None, f"no dumbbell in the band: {b0['cos2']}, {b0['S2']}")
    near(b1["fresh"], 0.5, 1e-12, "band fresh at t = 1")
    check("| 1 | 1.6 | 20 |" in p.stdout, "the table's second row starts | 1 | 1.6 | 20 |")

    # --report and --update
    kept = OUT / "kept" / "lateral" / "run"
    kept.mkdir(parents=True, exist_ok=True)
    shutil.copy(OUT / "fabric.json", kept / "fabric.json")
    doc = OUT / "doc.md"
    doc.write_text("before\n<!-- fabric:begin -->\nold\n<!-- fabric:end -->\nafter\n")
    p = run("--report", OUT / "kept", "--update", doc)
    row = "| run | 2.4 |  |  |  |  |  | 0.013 | 0.013 | 0.393 |  |"
    check(p.returncode == 0 and row in p.stdout, f"--report row {row!r}, got {p.returncode}: {p.stdout} {p.stderr}")
    text = doc.read_text()
    check(text.startswith("before\n<!-- fabric:begin -->\n| run |") and text.endswith(row + "\n<!-- fabric:end -->\nafter\n")
          and "old" not in text, f"--update wrote the block between the markers only: {text!r}")
    p = run("--report", OUT / "nothing")
    check(p.returncode == 1 and "fabric.json" in p.stderr, f"--report of an empty folder: exit 1, got {p.returncode}: {p.stderr}")

    # bad input
    bad = OUT / "bad"
    make_run(bad)
    dump = bad / "dumps" / "dump.0.lammpstrj"
    dump.write_text(dump.read_text().replace(" mol ", " molecule "))
    p = run(bad)
    check(p.returncode == 1 and "dump.0.lammpstrj" in p.stderr and "'mol'" in p.stderr,
          f"a dump without mol: exit 1 naming the file and column, got {p.returncode}: {p.stderr}")
    os.remove(bad / "scene.json")
    p = run(bad)
    check(p.returncode == 1 and "scene.json" in p.stderr, f"no scene.json: exit 1 naming it, got {p.returncode}: {p.stderr}")
    p = run(d, "--window", 0)
    check(p.returncode == 2 and "--window" in p.stderr, f"--window 0: exit 2 naming it, got {p.returncode}: {p.stderr}")

    print("fabric.py:", "FAILED" if failures else "all checks passed", f"({len(failures)} failures)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
