# reinsert.py: grainflow's reinsertion rule (include/grainflow/reinsertion.hpp) for
# benchmarks/lammps/discharge.in, run by LAMMPS' PYTHON package between runs.
#
# A body has left when its centre and every one of its circles are outside the
# silo (exit_rule 1: beyond x = half_width, the lateral orifice's wall;
# exit_rule 2: below y = 0, the base orifices), as Simulation::body_outside.
# It is put back at a random free place in a band above the bed: x uniform in
# [-half_width + r_b, half_width - r_b] (r_b its bounding radius), y uniform in
# [bottom + r_b, bottom + r_b + band), a random orientation (rigid bodies), at
# rest (speed_factor 0, grainflow's default), "free" meaning its bounding circle
# overlaps no other body's; after `attempts` failed tries the band moves up by
# its height. The band's bottom is fixed at the opening, `gap` above the top of
# the highest body. Differences from grainflow: bodies are tested every
# `chunk` steps (the runs between calls), not every step; the random stream is
# numpy's, not grainflow's.
#
# Every MPI rank runs the same code on the same gathered atoms with the same
# random stream, so all ranks make the same moves; rank 0 writes the log:
#   step time exits bodies_reinserted_so_far
# One rigid body is one molecule (fix property/atom mol); mol 0 is a free disc.
import ctypes
import math
import time

import numpy as np
from lammps import lammps

_state = {}


def _gather(L):
    n = L.get_natoms()
    x = np.ctypeslib.as_array(L.gather_atoms("x", 1, 3), shape=(3 * n,)).reshape(n, 3).copy()
    v = np.ctypeslib.as_array(L.gather_atoms("v", 1, 3), shape=(3 * n,)).reshape(n, 3).copy()
    w = np.ctypeslib.as_array(L.gather_atoms("omega", 1, 3), shape=(3 * n,)).reshape(n, 3).copy()
    r = np.ctypeslib.as_array(L.gather_atoms("radius", 1, 1), shape=(n,)).copy()
    mol = np.ctypeslib.as_array(L.gather_atoms("molecule", 0, 1), shape=(n,)).astype(np.int64)
    return x, v, w, r, mol


def _bodies(x, r, mol):
    """Body of each atom (dense index), body centres and bounding radii."""
    n = len(r)
    key = np.where(mol > 0, mol, -(np.arange(n) + 1))  # discs: a body each
    uniq, body = np.unique(key, return_inverse=True)
    nb = len(uniq)
    cnt = np.bincount(body, minlength=nb)
    cx = np.bincount(body, weights=x[:, 0], minlength=nb) / cnt  # equal circles: the centre of mass
    cy = np.bincount(body, weights=x[:, 1], minlength=nb) / cnt
    ext = np.hypot(x[:, 0] - cx[body], x[:, 1] - cy[body]) + r
    rb = np.zeros(nb)
    np.maximum.at(rb, body, ext)
    return body, cnt, cx, cy, rb


def _log(L, line):
    if L.extract_setting("world_rank") == 0:
        with open(_state["log"], "a") as f:
            f.write(line + "\n")


def init(ptr, logfile):
    """At the opening: fix the band (gap above the highest circle top; or the scene
    file's band_bottom when >= 0, grainflow's), seed the stream."""
    L = lammps(ptr=ptr)
    var = lambda name: float(L.extract_variable(name, None, 0))
    x, v, w, r, mol = _gather(L)
    _state.update(rule=int(var("exit_rule")), hw=var("half_width"), gap=var("reinsert_gap"),
                  band=var("reinsert_band"), attempts=int(var("reinsert_attempts")),
                  speed=var("reinsert_speed"), rng=np.random.default_rng(int(var("reinsert_seed"))),
                  log=logfile, total=0)
    fixed = var("band_bottom")  # >= 0: grainflow's band (a state exported after the opening)
    _state["bottom"] = fixed if fixed >= 0 else float(np.max(x[:, 1] + r)) + _state["gap"]
    if L.extract_setting("world_rank") == 0:
        with open(logfile, "w") as f:
            f.write("# reinsert.py: band bottom %.17g; step time exits total wall_seconds\n" % _state["bottom"])
            f.write("%d %.10g 0 0 %.6f\n" % (L.extract_global("ntimestep"), L.extract_global("atime"), time.perf_counter()))


def reinsert(ptr):
    L = lammps(ptr=ptr)
    s = _state
    x, v, w, r, mol = _gather(L)
    body, cnt, cx, cy, rb = _bodies(x, r, mol)
    hw = s["hw"]
    if s["rule"] == 1:
        atom_out = x[:, 0] - r >= hw
        centre_out = cx >= hw
    else:
        atom_out = x[:, 1] + r <= 0.0
        centre_out = cy <= 0.0
    out = centre_out & (np.bincount(body, weights=atom_out, minlength=len(cnt)) == cnt)
    exited = np.flatnonzero(out)
    step = L.extract_global("ntimestep")
    t = L.extract_global("atime")  # (dt constant: step * dt)
    if len(exited):
        rng = s["rng"]
        ox, oy = cx.copy(), cy.copy()
        # a body being moved is not an obstacle to itself, nor are other leavers
        ox[exited] = 1e150  # far away (1e150: its square is still finite)
        oy[exited] = 1e150
        for b in exited:
            rbb = rb[b]
            x_lo, x_hi = -hw + rbb, hw - rbb
            y_lo = s["bottom"] + rbb
            placed = False
            for level in range(1001):
                for _ in range(s["attempts"]):
                    px = rng.uniform(x_lo, x_hi)
                    py = y_lo + rng.uniform() * s["band"]
                    d2 = (ox - px) ** 2 + (oy - py) ** 2
                    if not np.any(d2 < (rb + rbb) ** 2):
                        placed = True
                        break
                if placed:
                    break
                y_lo += s["band"]
            if not placed:
                raise RuntimeError("reinsert.py: no free place for body %d at step %d" % (b, step))
            atoms = np.flatnonzero(body == b)
            th = rng.uniform(0.0, 2 * math.pi)
            c, sn = math.cos(th), math.sin(th)
            for a in atoms:  # rotate the body's circles about its centre by th
                dx, dy = x[a, 0] - cx[b], x[a, 1] - cy[b]
                x[a, 0] = px + c * dx - sn * dy
                x[a, 1] = py + sn * dx + c * dy
            v[atoms] *= s["speed"]
            w[atoms] *= s["speed"]
            ox[b], oy[b] = px, py
        for name, a in (("x", x), ("v", v), ("omega", w)):
            flat = np.ascontiguousarray(a.reshape(-1))
            L.scatter_atoms(name, 1, 3, flat.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    s["total"] += len(exited)
    _log(L, "%d %.10g %d %d %.6f" % (step, t, len(exited), s["total"], time.perf_counter()))
