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
# The band's bottom, when reinsert.py fixes it (band_bottom < 0 in the scene
# file), is grainflow's rule (Reinserter::fix_band, include/grainflow/reinsertion.hpp):
# `gap` above the highest top of a body's bounding circle (a dumbbell's centre
# + 1), not of its circles.
#
# Every MPI rank runs the same code on the same gathered atoms with the same
# random stream, so all ranks make the same moves; rank 0 writes the log:
#   step time exits bodies_reinserted_so_far wall_seconds
# and, when init is given an events file, one row per body that left, in the
# columns of grainflow's discharge.csv (include/grainflow/io/events.hpp):
#   time,body,kind,mass,orifice,x,y,vx,vy
# time: the step of the test (up to `chunk` steps after the body left); body:
# the body's id in the exported files (the order of its first atom); x, y, vx,
# vy: its centre of mass at that step.
# With a rigid-body file (init's third argument, not "none"), every call
# rewrites it from the atoms as `fix rigid/small infile` reads it: each
# dumbbell's mass, centre of mass, velocity, the exact 2D inertia of its
# circles (izz = sum m r^2/2 + m |c|^2, as grainflow/io/lammps.hpp's
# write_lammps_rigid_bodies) and the angular momentum izz omega. fix
# rigid/small with `infile FILE reinit yes` (discharge.in, settle.in) reads
# the file again at the setup of every run, positions and velocities
# included, so the file must hold the bodies as they are then: the moves of
# this function included.
# One rigid body is one molecule (fix property/atom mol); mol 0 is a free disc.
import ctypes
import math
import os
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
    if "mass" not in _state:  # the atoms' masses do not change
        _state["mass"] = np.ctypeslib.as_array(L.gather_atoms("rmass", 1, 1), shape=(n,)).copy()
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


def _body_ids(body, nb):
    """Each dense body's id in the exported files: bodies in the order of their first atom."""
    first = np.full(nb, np.iinfo(np.int64).max)
    np.minimum.at(first, body, np.arange(len(body)))
    ids = np.empty(nb, dtype=np.int64)
    ids[np.argsort(first)] = np.arange(nb)
    return ids


def _write_rigid(L, x, v, w, r, mol):
    """The fix rigid/small infile of the dumbbells as the atoms are now, with
    the exact 2D inertia (see the top of this file); written whole (a temporary
    name, then a rename)."""
    if L.extract_setting("world_rank") != 0:
        return
    m = _state["mass"]
    sel = np.flatnonzero(mol > 0)
    uniq, body = np.unique(mol[sel], return_inverse=True)
    nb = len(uniq)
    ms = m[sel]
    mt = np.bincount(body, weights=ms, minlength=nb)
    cx = np.bincount(body, weights=ms * x[sel, 0], minlength=nb) / mt
    cy = np.bincount(body, weights=ms * x[sel, 1], minlength=nb) / mt
    vx = np.bincount(body, weights=ms * v[sel, 0], minlength=nb) / mt
    vy = np.bincount(body, weights=ms * v[sel, 1], minlength=nb) / mt
    wz = np.bincount(body, weights=w[sel, 2], minlength=nb) / np.bincount(body, minlength=nb)
    dx, dy, rr = x[sel, 0] - cx[body], x[sel, 1] - cy[body], r[sel]
    s = 0.4 * ms * rr * rr  # the in-plane components as LAMMPS computes them (3D spheres)
    ixx = np.bincount(body, weights=ms * dy * dy + s, minlength=nb)
    iyy = np.bincount(body, weights=ms * dx * dx + s, minlength=nb)
    izz = np.bincount(body, weights=0.5 * ms * rr * rr + ms * (dx * dx + dy * dy), minlength=nb)
    ixy = np.bincount(body, weights=-ms * dx * dy, minlength=nb)
    row = "%d %r %r %r 0 %r %r %r %r 0 0 %r %r 0 0 0 %r 0 0 0\n"  # repr: the shortest exact digits
    lz = izz * wz
    path = _state["rigid"]
    with open(path + ".next", "w") as f:
        f.write("# fix rigid/small infile from benchmarks/lammps/reinsert.py (exact 2D inertia): id masstotal "
                "xcm ycm zcm ixx iyy izz ixy ixz iyz vxcm vycm vzcm lx ly lz ixcm iycm izcm\n%d\n" % nb)
        f.write("".join(row % t for t in zip(uniq.tolist(), mt.tolist(), cx.tolist(), cy.tolist(), ixx.tolist(),
                                                  iyy.tolist(), izz.tolist(), ixy.tolist(), vx.tolist(), vy.tolist(),
                                                  lz.tolist())))
    os.replace(path + ".next", path)


def init(ptr, logfile, events="none", rigid="none"):
    """At the opening: fix the band (grainflow's rule, gap above the highest top of
    a body's bounding circle; or the scene file's band_bottom when >= 0,
    grainflow's own band), seed the stream, start the log and the events file
    (not "none"), write the rigid-body file (not "none")."""
    L = lammps(ptr=ptr)
    # (equal-style variables only: the Python module frees what it gets as an
    # equal-style variable's double, and a string-style variable's own text
    # freed so corrupts LAMMPS' heap: benchmarks/lammps/settle.in)
    var = lambda name: float(L.extract_variable(name, None, 0))
    _state.clear()
    x, v, w, r, mol = _gather(L)
    _state.update(rule=int(var("exit_rule")), hw=var("half_width"), gap=var("reinsert_gap"),
                  band=var("reinsert_band"), attempts=int(var("reinsert_attempts")),
                  speed=var("reinsert_speed"), rng=np.random.default_rng(int(var("reinsert_seed"))),
                  log=logfile, total=0, events=None if events == "none" else events,
                  rigid=None if rigid == "none" else rigid)
    fixed = var("band_bottom")  # >= 0: grainflow's band (a state exported after the opening)
    body, cnt, cx, cy, rb = _bodies(x, r, mol)
    _state["bottom"] = fixed if fixed >= 0 else float(np.max(cy + rb)) + _state["gap"]
    if L.extract_setting("world_rank") == 0:
        with open(logfile, "w") as f:
            f.write("# reinsert.py: band bottom %.17g; step time exits total wall_seconds\n" % _state["bottom"])
            f.write("%d %.10g 0 0 %.6f\n" % (L.extract_global("ntimestep"), L.extract_global("atime"), time.perf_counter()))
        if _state["events"]:
            with open(_state["events"], "w") as f:
                f.write("time,body,kind,mass,orifice,x,y,vx,vy\n")
    if _state["rigid"]:
        _write_rigid(L, x, v, w, r, mol)


def rigidfile(ptr):
    """Rewrites the rigid-body file from the atoms (benchmarks/lammps/settle.in
    between its runs); nothing without one."""
    if _state.get("rigid"):
        L = lammps(ptr=ptr)
        _write_rigid(L, *_gather(L))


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
    if len(exited) and _state["events"] and L.extract_setting("world_rank") == 0:
        m = _state["mass"]
        mb = np.bincount(body, weights=m, minlength=len(cnt))
        vxb = np.bincount(body, weights=m * v[:, 0], minlength=len(cnt)) / mb
        vyb = np.bincount(body, weights=m * v[:, 1], minlength=len(cnt)) / mb
        ids = _body_ids(body, len(cnt))
        with open(_state["events"], "a") as f:
            for b in exited:
                f.write("%.10g,%d,%s,%.17g,0,%.17g,%.17g,%.17g,%.17g\n" % (
                    t, ids[b], "disc" if cnt[b] == 1 else "dumbbell", mb[b], cx[b], cy[b], vxb[b], vyb[b]))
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
    if s["rigid"]:
        _write_rigid(L, x, v, w, r, mol)
    s["total"] += len(exited)
    _log(L, "%d %.10g %d %d %.6f" % (step, t, len(exited), s["total"], time.perf_counter()))
