#!/usr/bin/env python3
"""Test of benchmarks/lammps/study_q.py (the collect step of
benchmarks/lammps/study_q.sh) on runs whose answers are known.

A fake study folder: clockwork discharge streams (one event every 1/Q, so a
window holds exactly Q x its length of mass, and every block the same), in
the two files' formats (grainflow's discharge.csv in run/, LAMMPS' events.csv),
and hand-made beds:

  1. Q per group: grainflow's three seeds at Q = 10, 12, 14 from t = 2 (half
     that rate before: the transient): mean 12, e_seeds = std / sqrt(3) =
     2 / sqrt(3), e_blocks = 0 (clockwork), so the quoted error is e_seeds.
  2. LAMMPS on the same seeds' beds at 11, 14, 14: the unpaired difference
     -1 over the combined error, and the paired one: per-seed differences
     -1, -2, 0, mean -1, error 1 / sqrt(3), z = -sqrt(3).
  3. One run whose rate steps from 5 to 15 at t = 20 in the window 2 .. 32:
     blocks of 6 give 5, 5, 5, 15, 15 (the edges 2, 8, .., 32), the block error
     std / sqrt(5) = sqrt(30) / sqrt(5), Q = (18 x 5 + 12 x 15) / 30 = 9, and it
     is flagged a single run (error = block error).
  4. The transient: windows of 5 from the opening, the first (0 .. 5) holding
     2 units at Q/2 and 3 at Q: 0.8 Q.
  5. Per kind: a mixture whose events alternate disc and dumbbell: each kind
     half of Q.
  6. Beds: all dumbbells lying (cos 2 theta = 1) and all standing (-1), and
     the area fraction of a square lattice of touching discs, pi/4.
  7. A run of the plan without result.json is listed as missing; a folder that
     is not a study folder is an error (non-zero exit).

Usage: check_study_q.py PYTHON SCRIPT OUT_DIR
"""
import json
import math
import pathlib
import shutil
import subprocess
import sys


def clockwork(pieces, kinds=("disc",)):
    """Event times of a stream of rate r on each piece (a, b, r) of the time axis
    ((b - a) r a whole number): one event every 1 / r at the middle of its
    interval, each of mass 1, the kinds in turn."""
    ev = []
    for a, b, r in pieces:
        n = round((b - a) * r)
        assert abs(n - (b - a) * r) < 1e-9
        ev += [a + (k + 0.5) / r for k in range(n)]
    return [(t, kinds[i % len(kinds)]) for i, t in enumerate(ev)]


def write_events(path, ev):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write("time,body,kind,mass,orifice,x,y,vx,vy\n")
        for i, (t, kind) in enumerate(ev):
            f.write("%.17g,%d,%s,1,0,50,5,1,0\n" % (t, i, kind))


def write_bed(path, kind):
    """A LAMMPS data file: 'lying'/'standing' dumbbells (d = 1) on a grid, or a
    square lattice of touching discs of d = sqrt(2) (area fraction pi/4)."""
    atoms, mols = [], []
    if kind == "discs":
        d = math.sqrt(2)
        for j in range(40):
            for i in range(14):
                atoms.append((d, -10 + d / 2 + i * d, d / 2 + j * d))
                mols.append(0)
    else:
        m = 0
        for j in range(20):
            for i in range(5):
                m += 1
                cx, cy = -8 + 4 * i, 2 + 3 * j
                for s in (-0.5, 0.5):
                    atoms.append((1.0, cx + s, cy) if kind == "lying" else (1.0, cx, cy + s))
                    mols.append(m)
    with open(path, "w") as f:
        f.write("test bed\n\n%d atoms\n2 atom types\n\n-12 12 xlo xhi\n-5 80 ylo yhi\n-0.5 0.5 zlo zhi\n\n" % len(atoms))
        f.write("Atoms # sphere\n\n")
        for i, (d, x, y) in enumerate(atoms):
            f.write("%d 1 %.17g 1 %.17g %.17g 0\n" % (i + 1, d, x, y))
        f.write("\nMolecules\n\n")
        for i, m in enumerate(mols):
            f.write("%d %d\n" % (i + 1, m))


def main():
    python, script, out = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    shutil.rmtree(out, ignore_errors=True)
    runs = out / "runs"
    beds = out / "beds"
    beds.mkdir(parents=True)
    for k in ("lying", "standing", "discs"):
        write_bed(beds / (k + ".data"), k)
    names = []

    def run(name, code, variant, comp, seed, ev, bed, grainflow_layout):
        d = runs / name
        events = "run/discharge.csv" if grainflow_layout else "events.csv"
        write_events(d / events, ev)
        res = {"code": code, "variant": variant, "composition": comp, "seed": seed, "warm": 2.0, "end_time": 32.0,
               "events": events, "bed_data": str(beds / (bed + ".data")), "half_width": 10.0}
        (d / "result.json").write_text(json.dumps(res))
        names.append(name)

    for s, q in ((1, 10.0), (2, 12.0), (3, 14.0)):
        run("g_disc_s%d" % s, "grainflow", "bed", "disc", s, clockwork([(0, 2, q / 2), (2, 32, q)]), "discs", True)
    for s, q in ((1, 11.0), (2, 14.0), (3, 14.0)):
        run("l_disc_s%d" % s, "lammps", "bed", "disc", s, clockwork([(0, 2, q / 2), (2, 32, q)]), "discs", False)
    run("lfill_disc_s1", "lammps", "fill", "disc", 1, clockwork([(0, 20, 5.0), (20, 32, 15.0)]), "discs", False)
    for s, bed in ((1, "lying"), (2, "standing")):
        run("g_mix_s%d" % s, "grainflow", "bed", "mix", s, clockwork([(0, 32, 8.0)], ("disc", "dumbbell")), bed, True)
    plan = {"runs": names + ["l_mix_s1"]}
    (out / "plan.json").write_text(json.dumps(plan))

    p = subprocess.run([python, script, str(out)], capture_output=True, text=True)
    fails = []

    def check(cond, what):
        print(("ok   " if cond else "FAIL ") + what)
        if not cond:
            fails.append(what)

    check(p.returncode == 0, "exit status 0 (%d: %s)" % (p.returncode, p.stderr.strip()[-300:]))
    res = json.loads((out / "study_q.json").read_text())
    check((out / "study_q.md").exists() and "| disc |" in (out / "study_q.md").read_text(), "study_q.md written")
    g = {(x["composition"], x["code"], x["variant"]): x for x in res["groups"]}
    close = lambda a, b, tol=1e-9: a is not None and abs(a - b) <= tol * max(1.0, abs(b))

    gd = g[("disc", "grainflow", "bed")]
    check(close(gd["Q"], 12.0), "grainflow discs: Q = 12 (%r)" % gd["Q"])
    check(close(gd["e_seeds"], 2 / math.sqrt(3)), "e_seeds = 2 / sqrt(3) (%r)" % gd["e_seeds"])
    check(close(gd["e_blocks"], 0.0, 1e-9), "clockwork: e_blocks = 0 (%r)" % gd["e_blocks"])
    check(close(gd["error"], 2 / math.sqrt(3)), "the quoted error is the larger, e_seeds (%r)" % gd["error"])
    check([round(q, 9) for q in gd["Q_runs"]] == [10.0, 12.0, 14.0], "Q per run 10, 12, 14 (%r)" % gd["Q_runs"])
    check(close(gd["transient"][0]["Q"], 0.8 * 12.0), "transient 0 .. 5: 0.8 Q (%r)" % gd["transient"][0]["Q"])
    check(close(gd["transient"][1]["Q"], 12.0), "transient 5 .. 10: Q (%r)" % gd["transient"][1]["Q"])

    c = [x for x in res["comparisons"] if x["composition"] == "disc" and x["name"].startswith("grainflow - LAMMPS, same")][0]
    el = g[("disc", "lammps", "bed")]["e_seeds"]
    check(close(c["difference"], -1.0), "difference grainflow - LAMMPS = -1 (%r)" % c["difference"])
    check(close(c["z"], -1.0 / math.sqrt(gd["error"] ** 2 + el ** 2)), "unpaired z (%r)" % c["z"])
    check(close(c["paired"]["difference"], -1.0) and close(c["paired"]["error"], 1 / math.sqrt(3)),
          "paired: -1 +- 1 / sqrt(3) (%r +- %r)" % (c["paired"]["difference"], c["paired"]["error"]))
    check(close(c["paired"]["z"], -math.sqrt(3)), "paired z = -sqrt(3) (%r)" % c["paired"]["z"])
    check(close(c["paired"]["t95"], 4.303), "t95 of 2 degrees of freedom (%r)" % c["paired"]["t95"])

    gf = g[("disc", "lammps", "fill")]
    check(close(gf["Q"], 9.0), "rate step 5 -> 15 at t = 20: Q = 9 (%r)" % gf["Q"])
    check(close(gf["e_blocks"], math.sqrt(30) / math.sqrt(5)), "its block error sqrt(30 / 5) (%r)" % gf["e_blocks"])
    check(gf["single_run"] and close(gf["error"], gf["e_blocks"]), "one run: flagged, error = block error")

    gm = g[("mix", "grainflow", "bed")]
    check(close(gm["Q_kind"]["disc"]["Q"], 4.0) and close(gm["Q_kind"]["dumbbell"]["Q"], 4.0),
          "mixture: each kind half of Q = 8 (%r)" % gm["Q_kind"])
    bed = {r["name"]: r["bed"] for r in res["runs"]}
    check(close(bed["g_mix_s1"]["nematic_cos2theta"], 1.0), "lying dumbbells: cos 2 theta = 1 (%r)" % bed["g_mix_s1"]["nematic_cos2theta"])
    check(close(bed["g_mix_s2"]["nematic_cos2theta"], -1.0), "standing: -1 (%r)" % bed["g_mix_s2"]["nematic_cos2theta"])
    phi = bed["g_disc_s1"]["area_fraction"]
    check(abs(phi - math.pi / 4 * 14 * math.sqrt(2) / 20) < 0.03,
          "square lattice of discs across 14 d sqrt(2) of the 20 wide silo: pi/4 x 0.99 (%r)" % phi)
    check(res["missing"] == ["l_mix_s1"], "the plan's run without result.json is missing (%r)" % res["missing"])

    q = subprocess.run([python, script, str(out / "runs" / "g_disc_s1")], capture_output=True, text=True)
    check(q.returncode != 0 and "study_q.sh manifest" in (q.stderr + q.stdout), "not a study folder: an error")
    if fails:
        print("%d checks failed" % len(fails))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
