#!/usr/bin/env python3
"""LAMMPS' dumbbells with the exact 2D inertia between runs: the way
benchmarks/lammps/discharge.in (-var rigid2d) and settle.in give it, `fix
rigid/small molecule infile FILE reinit yes` with FILE rewritten from the
atoms by benchmarks/lammps/reinsert.py before every run (CTest
`lammps_rigid_infile`, label lammps).

Four dumbbells of the study (two touching circles of d = 1, mass pi/2) fly and
spin under gravity (no contact in the time), in Debian's LAMMPS (lmp, with its
PYTHON package) running reinsert.py's own functions. Checked:

  1. the principal moments of inertia LAMMPS integrates: 3 pi/16 = 0.589
     about the normal to the plane, 7 pi/40 = 0.550 and pi/20 in it;
  2. a run of 2000 steps and two runs of 1000 with the file rewritten between
     them (reinsert.rigidfile) end at the same state, to 1e-12 d and 1e-12
     sqrt(g d) (round-off: the file holds the state to its last digit, but the
     centre of mass and the body frame are computed again from it);
  3. a body's atoms moved by +2 in x between two runs (as reinsert.py moves a
     reinserted body) with the file rewritten: the body goes on from there
     (free flight: 2 to the right of the unmoved run's, to 1e-9 d);
  4. with `infile` alone (reinit off, LAMMPS' default with a file) the same move
     is lost: the fix keeps its own bodies (why discharge.in adds reinit yes);
     only the first half kick of the next run feels the moved atoms, through
     the torque the fix sums from their positions (measured 8.6e-6 d at the
     end: the bound is 1e-4 d, against the 2 d of the move).

Usage: rigid_infile.py LMP BENCHMARKS_LAMMPS_DIR WORK_DIR
"""
import math
import os
import subprocess
import sys

lmp, here, work = sys.argv[1], os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
os.makedirs(work, exist_ok=True)
data = os.path.join(work, "dumbbells.data")
m_c, r = math.pi / 4, 0.5
rho = m_c / (4.0 / 3.0 * math.pi * r ** 3)  # LAMMPS' mass = density 4/3 pi r^3 (grainflow/io/lammps.hpp)
bodies = [(-6.0, 5.0, 0.3, 1.0), (-2.0, 6.0, 1.1, -0.5), (2.0, 5.5, 2.0, 2.0), (6.0, 5.0, -0.7, 0.0)]
with open(data, "w") as f:
    f.write("dumbbells\n\n%d atoms\n2 atom types\n\n-10 10 xlo xhi\n-1 20 ylo yhi\n-0.5 0.5 zlo zhi\n\n" % (2 * len(bodies)))
    f.write("Atoms # sphere\n\n")
    for b, (x, y, th, w) in enumerate(bodies):
        for k, s in enumerate((-0.5, 0.5)):
            f.write("%d 2 1 %.17g %.17g %.17g 0\n" % (2 * b + k + 1, rho, x + s * math.cos(th), y + s * math.sin(th)))
    f.write("\nVelocities\n\n")
    for b, (x, y, th, w) in enumerate(bodies):
        for k, s in enumerate((-0.5, 0.5)):  # v = omega x offset, the spin the body's
            f.write("%d %.17g %.17g 0 0 0 %.17g\n" % (2 * b + k + 1, -w * s * math.sin(th), w * s * math.cos(th), w))
    f.write("\nMolecules\n\n")
    for i in range(2 * len(bodies)):
        f.write("%d %d\n" % (i + 1, i // 2 + 1))

# the runs: one of 2000 steps; two of 1000 with the file rewritten between; the
# same with body 4 moved by +2 between them; that with infile but no reinit
INPUT = """
units lj
dimension 2
boundary f f p
atom_style sphere
atom_modify map array
fix pmol all property/atom mol ghost yes
read_data %(data)s fix pmol NULL Molecules
pair_style gran/hertz/history 2e6 2.45e6 1000 1000 0.5 1
pair_coeff * *
comm_modify vel yes
neigh_modify exclude molecule/intra all
fix gravity all gravity 1.0 vector 0 -1 0
variable exit_rule equal 1
variable half_width equal 10
variable band_bottom equal -1
variable reinsert_gap equal 2.0
variable reinsert_band equal 4.0
variable reinsert_attempts equal 200
variable reinsert_speed equal 0.0
variable reinsert_seed equal 1
python init input 4 SELF %(w)s/%(tag)s.rlog none %(w)s/%(tag)s.infile format psss file %(here)s/reinsert.py
python rigidfile input 1 SELF format p exists
python init invoke
python move input 1 SELF format p here \"\"\"
import ctypes
import numpy as np
from lammps import lammps
def move(ptr):
    L = lammps(ptr=ptr)
    n = L.get_natoms()
    x = np.ctypeslib.as_array(L.gather_atoms("x", 1, 3), shape=(3 * n,)).reshape(n, 3).copy()
    x[6:8, 0] += 2.0
    flat = np.ascontiguousarray(x.reshape(-1))
    L.scatter_atoms("x", 1, 3, flat.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
\"\"\"
fix r all rigid/small molecule infile %(w)s/%(tag)s.infile %(reinit)s
fix 2d all enforce2d
timestep 1e-4
compute rl all rigid/local r inertiax inertiay inertiaz
compute rlmax all reduce max c_rl[1] c_rl[2] c_rl[3]
compute rlmin all reduce min c_rl[1] c_rl[2] c_rl[3]
thermo_style custom step c_rlmax[1] c_rlmax[2] c_rlmax[3] c_rlmin[1] c_rlmin[2] c_rlmin[3]
thermo_modify format float %%.17g
run 0 post no
print "inertia $(c_rlmax[1]:%%.17g) $(c_rlmax[2]:%%.17g) $(c_rlmax[3]:%%.17g) $(c_rlmin[1]:%%.17g) $(c_rlmin[2]:%%.17g) $(c_rlmin[3]:%%.17g)"
%(runs)s
write_dump all custom %(w)s/%(tag)s.dump id x y vx vy modify format float %%.17g sort id
"""
RUNS = {"one": ("reinit yes", "run 2000 pre yes post no"),
        "two": ("reinit yes", "run 1000 pre yes post no\npython rigidfile invoke\nrun 1000 pre yes post no"),
        "moved": ("reinit yes", "run 1000 pre yes post no\npython move invoke\npython rigidfile invoke\n"
                                "run 1000 pre yes post no"),
        "noreinit": ("", "run 1000 pre yes post no\npython move invoke\npython rigidfile invoke\n"
                         "run 1000 pre yes post no")}


def run(tag):
    reinit, runs = RUNS[tag]
    inp = os.path.join(work, tag + ".in")
    with open(inp, "w") as f:
        f.write(INPUT % {"data": data, "w": work, "tag": tag, "here": here, "reinit": reinit, "runs": runs})
    log = os.path.join(work, tag + ".log")
    p = subprocess.run([lmp, "-in", inp, "-log", log, "-screen", "none", "-nocite"], cwd=work,
                       env=dict(os.environ, OMP_NUM_THREADS="1"), capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit("rigid_infile.py: LAMMPS failed (%d) for %s: see %s\n%s" % (p.returncode, tag, log, p.stderr[-2000:]))
    inertia = None
    with open(log) as f:
        for line in f:
            if line.startswith("inertia "):
                inertia = [float(v) for v in line.split()[1:]]
    rows = {}
    with open(os.path.join(work, tag + ".dump")) as f:
        lines = f.read().split("\n")
    at = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
    for l in lines[at + 1:]:
        if l.strip():
            v = l.split()
            rows[int(v[0])] = [float(x) for x in v[1:]]
    return inertia, rows


fails = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        fails.append(what)


res = {t: run(t) for t in RUNS}
inertia = res["one"][0]
moments = sorted(inertia[:3])  # the largest of each principal moment over the (equal) bodies
check(abs(moments[2] - 3 * math.pi / 16) < 1e-12 and abs(moments[1] - 7 * math.pi / 40) < 1e-12
      and abs(moments[0] - math.pi / 20) < 1e-12 and max(abs(a - b) for a, b in zip(inertia[:3], inertia[3:])) < 1e-12,
      "principal moments %r: 3 pi/16 about the normal, 7 pi/40 and pi/20 in the plane, every body" % moments)
one, two, moved, noreinit = (res[t][1] for t in ("one", "two", "moved", "noreinit"))
dx = max(abs(one[i][k] - two[i][k]) for i in one for k in (0, 1))
dv = max(abs(one[i][k] - two[i][k]) for i in one for k in (2, 3))
check(dx < 1e-12 and dv < 1e-12, "2000 steps against 1000 + the file rewritten + 1000: |dx| %.2g d, |dv| %.2g" % (dx, dv))
travel = abs(one[1][1] - (5.0 - 0.5 * math.sin(0.3)))  # atom 1's height from its start
check(travel > 0.01, "the bodies moved in those steps (%.3g d)" % travel)
shift = [moved[i][0] - one[i][0] for i in (7, 8)]
check(all(abs(s - 2.0) < 1e-9 for s in shift), "a body moved by +2 between runs, the file rewritten: +2 at the end (%r)" % shift)
rest = max(abs(moved[i][k] - one[i][k]) for i in one if i not in (7, 8) for k in range(4))
check(rest < 1e-12, "the other bodies as in the unmoved run (%.2g)" % rest)
shift = [noreinit[i][0] - one[i][0] for i in (7, 8)]
check(all(abs(s) < 1e-4 for s in shift), "infile without reinit yes: the move is lost, the fix keeps its bodies (%r)" % shift)
if fails:
    print("%d checks failed" % len(fails))
    sys.exit(1)
print("all checks passed")
