#!/usr/bin/env python3
"""The settled-bed cache of the grainflow program (docs/scenes.md, "The bed cache").

  * reuse: a scene that differs from the bed's only in a key that is not an
    input of the bed (an orifice's width or place, the discharge, the
    observers, the threads, ...) loads the cached bed, and that bed is, byte
    for byte, the one a fresh settle of that scene makes;
  * no reuse: each key that is an input (include/grainflow/bed.hpp, inputs())
    changed alone settles a new bed, and the inputs file beside it differs in
    that input; every entry of the inputs files is changed by some key here or
    is listed as no scene's (NOT_FROM_SCENES), so a new input of the hash
    fails this test until a scene key for it is added here;
  * damage: a cached bed cut short, damaged inside, replaced by another
    seed's, or with a sum or inputs file that is not its own, is never used:
    the program says which file and why, settles the bed again (the same bytes
    as the good bed) and replaces it; `validate` warns and changes nothing; a
    run from a damaged bed ends where a run from the good bed does;
  * two processes: two runs making one bed at once (one settles, the other
    waits and loads it), two settles of one damaged bed at once, a lock left
    by a process that is gone (taken over) and one held by a live process
    (waited for). tests/sweep/check_sweep.py checks two `settle`s of a new
    bed; these are the cases it leaves out.

Usage: bed_cache.py GRAINFLOW TINY_JSON WORK_DIR
"""
import copy
import json
import pathlib
import re
import shutil
import socket
import subprocess
import sys
import time

GF = str(pathlib.Path(sys.argv[1]).resolve())
TINY, WORK = (pathlib.Path(a).resolve() for a in sys.argv[2:4])
BEDS = WORK / "beds"
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)
    return cond


def gf(*args, env=None):
    return subprocess.run([GF, *args], cwd=WORK, capture_output=True, text=True, timeout=300, env=env)


def base_scene(**geometry):
    """tiny.json's scene, 120 bodies in a silo 16 wide, no observers: a bed settles in about a second."""
    j = json.loads(TINY.read_text())
    j.pop("$comment")
    j["geometry"] = {"silo": "lateral", "half_width": 8, "W": 6, "bottom": 0.5, **geometry}
    j["particles"]["N"] = 120
    j["phases"]["settle"]["cache"] = str(BEDS)
    j["phases"]["discharge"]["time"] = 5
    j["observers"] = {}
    j["outputs"] = {"checkpoint_every": 0}
    return j


serial = [0]


def write(scene):
    serial[0] += 1
    f = WORK / f"scene{serial[0]}.json"
    f.write_text(json.dumps(scene, indent=1))
    return f


def beds(folder=BEDS):
    return sorted(folder.glob("*.ckpt")) if folder.exists() else []


def leaves(j, prefix=""):
    out = {}
    for k, v in j.items():
        p = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(leaves(v, p))
        else:
            out[p] = v
    return out


def edited(scene, path, value):
    s = copy.deepcopy(scene)
    d = s
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    d[keys[-1]] = value
    return s


def settle(scene, folder=None):
    s = scene if folder is None else edited(scene, "phases.settle.cache", str(folder))
    return gf("settle", str(write(s)))


# ---- the inputs, one at a time -------------------------------------------------------------

LATERAL = base_scene()
BASE = base_scene(silo="base_orifices", half_width=8, W=3, L=2)
del BASE["geometry"]["bottom"]
HOPPER = base_scene(silo="hopper", half_width=8, W=3)
del HOPPER["geometry"]["bottom"]
DISCS = edited(LATERAL, "particles.X_db", 0)
UNIFORM = edited(DISCS, "particles.sizes", {"distribution": "uniform", "spread": 0.1})
GAUSSIAN = edited(DISCS, "particles.sizes", {"distribution": "gaussian", "spread": 0.1})

# (the scene the key is changed in, the key, its new value): each must settle a new bed
INPUTS = [
    (LATERAL, "particles.N", 130), (LATERAL, "particles.X_db", 0.4), (LATERAL, "particles.X_db", 0),
    (LATERAL, "particles.seed", 4), (LATERAL, "particles.fill", "lattice"), (LATERAL, "particles.fill_phi", 0.3),
    (LATERAL, "contact.k_n", 1.5e6), (LATERAL, "contact.k_t", 2e6), (LATERAL, "contact.gamma_n", 900),
    (LATERAL, "contact.gamma_t", 900), (LATERAL, "contact.mu", 0.4), (LATERAL, "contact.limit_damping", True),
    (LATERAL, "geometry", BASE["geometry"]), (LATERAL, "geometry", HOPPER["geometry"]),  # the silo
    (LATERAL, "geometry.half_width", 9), (LATERAL, "geometry.wall_height", 60),
    (LATERAL, "geometry.side", "left"),  # the closed side wall has the closed orifice's segments
    (LATERAL, "phases.settle.threshold", 2e-3), (LATERAL, "phases.settle.fill_dt", 1.5e-4), (LATERAL, "dt", 0.9e-4),
    (HOPPER, "geometry.half_angle", 35), (HOPPER, "geometry.W", 3.5),
    (DISCS, "particles.sizes", {"distribution": "uniform", "spread": 0.1}),
    (UNIFORM, "particles.sizes.spread", 0.12), (UNIFORM, "particles.sizes.distribution", "gaussian"),
    (GAUSSIAN, "particles.sizes.cutoff", 1.5),
]
# the same bed: loaded from the cache, and what a fresh settle of the changed scene makes
NOT_INPUTS = [
    (LATERAL, "geometry.W", 5), (LATERAL, "geometry.bottom", 1),
    (BASE, "geometry.L", 3), (BASE, "geometry.W", 2.5),
    (LATERAL, "phases.settle.max_time", 300), (LATERAL, "phases.discharge.time", 7),
    (LATERAL, "phases.discharge.reinsertion.gap", 3), (LATERAL, "phases.discharge.reinsertion.speed_factor", 0.5),
    (LATERAL, "threads", 2), (LATERAL, "observers.coarse_grain", {}), (LATERAL, "outputs.dump_every", 1),
]
# entries of the inputs file no scene key changes: the file's format, the one law's
# name, the run's gravity, skin and sorting (SimulationDef) and the random fill's
# clearance (FillDef), fixed by the program
NOT_FROM_SCENES = {"bed_format", "checkpoint_format", "law.name", "run.gravity", "run.skin", "run.sort_bodies",
                   "fill.clearance"}


def inputs_of(bed):
    return json.loads(bed.with_suffix(".json").read_text())


def check_inputs():
    made = {}  # the base scenes' beds
    for sc in (LATERAL, BASE, HOPPER, DISCS, UNIFORM, GAUSSIAN):
        before = set(beds())
        p = settle(sc)
        new = set(beds()) - before
        if check(p.returncode == 0 and "settled in" in p.stderr and len(new) == 1,
                 f"a base scene settles one bed: exit {p.returncode}, {len(new)} new: {p.stderr[-800:]}"):
            made[id(sc)] = new.pop()
    if len(made) < 6:
        return None
    changed = set()
    every = set()
    for sc, key, value in INPUTS:
        base_bed = made[id(sc)]
        p = settle(edited(sc, key, value))
        what = f"{key} = {json.dumps(value)}"
        # the bed it settled, or loaded (another base scene's: X_db = 0 is DISCS' bed), never the base's
        used = re.findall(r"^grainflow: (?:saved the settled bed to|loaded the settled bed) (\S+)(?: \(.*\))?$", p.stderr, re.M)
        if not check(p.returncode == 0 and len(used) == 1 and pathlib.Path(used[0]) != base_bed,
                     f"{what}: an input of the bed, so not the base scene's bed {base_bed.name}; got exit "
                     f"{p.returncode}: {p.stderr[-600:]}"):
            continue
        a, b = leaves(inputs_of(base_bed)), leaves(inputs_of(pathlib.Path(used[0])))
        diff = {k for k in set(a) | set(b) if a.get(k) != b.get(k)}
        check(diff, f"{what}: a new bed whose inputs file is the same as the base's")
        changed |= diff
        every |= set(a) | set(b)
    for k, (sc, key, value) in enumerate(NOT_INPUTS):
        base_bed = made[id(sc)]
        what = f"{key} = {json.dumps(value)}"
        before = set(beds())
        p = settle(edited(sc, key, value))
        check(p.returncode == 0 and f"loaded the settled bed {base_bed}\n" in p.stderr and set(beds()) == before,
              f"{what}: not an input, so the cached bed is loaded; got exit {p.returncode}: {p.stderr[-600:]}")
        fresh = WORK / "fresh" / f"{k}_{key}"
        p = settle(edited(sc, key, value), fresh)
        got = beds(fresh)
        check(p.returncode == 0 and len(got) == 1 and got[0].name == base_bed.name and
              got[0].read_bytes() == base_bed.read_bytes(),
              f"{what}: a fresh settle makes the cached bed's bytes (so reusing it is right): exit {p.returncode}, "
              f"{[g.name for g in got]} against {base_bed.name}")
    for sc in made.values():
        every |= set(leaves(inputs_of(sc)))
    missing = every - changed - NOT_FROM_SCENES
    check(not missing, f"inputs of the bed that no scene key here changes: {sorted(missing)} (add the key to INPUTS, "
                       f"or the entry to NOT_FROM_SCENES)")
    check(not (changed & NOT_FROM_SCENES), f"NOT_FROM_SCENES entries a scene changed: {sorted(changed & NOT_FROM_SCENES)}")
    return made[id(LATERAL)]


# ---- damaged beds --------------------------------------------------------------------------

def files(bed):
    return {s: bed.with_suffix(s) for s in (".ckpt", ".json", ".sum")}


def check_damage(bed):
    good = {s: f.read_bytes() for s, f in files(bed).items()}
    other = [b for b in beds() if "_seed4_" in b.name]
    check(len(other) == 1, f"seed 4's bed from the inputs' checks: {other}")

    def restore():
        for s, f in files(bed).items():
            f.write_bytes(good[s])

    ck, n = good[".ckpt"], len(good[".ckpt"])
    cases = [
        ("the .ckpt cut to half", lambda: bed.write_bytes(ck[: n // 2]), "is truncated"),
        ("the .ckpt emptied", lambda: bed.write_bytes(b""), "is not a grainflow checkpoint"),
        ("a byte of the .ckpt changed", lambda: bed.write_bytes(ck[: n // 2] + bytes([ck[n // 2] ^ 1]) + ck[n // 2 + 1:]),
         "is corrupt: the checksum"),
        ("another seed's bed over the .ckpt", lambda: bed.write_bytes(other[0].read_bytes()), "is not the bed saved with"),
        ("the .sum not a sum file", lambda: files(bed)[".sum"].write_text("hello\n"), "is not a bed's sum file"),
        ("the .sum of other inputs", lambda: files(bed)[".sum"].write_text(
            "grainflow-bed 1 0123456789abcdef " + good[".sum"].decode().split()[3] + "\n"), "was saved for other inputs"),
        ("the .json cut short", lambda: files(bed)[".json"].write_bytes(good[".json"][:40]),
         "does not hold these inputs"),
        # a bed saved before sum files (none beside it), then cut short: its own checksum refuses it
        ("no .sum and the .ckpt cut to half", lambda: (files(bed)[".sum"].unlink(), bed.write_bytes(ck[: n // 2])),
         "is truncated"),
    ]
    scene = write(LATERAL)
    for what, damage, fragment in cases:
        restore()
        damage()
        damaged = {s: f.read_bytes() if f.exists() else None for s, f in files(bed).items()}
        v = gf("validate", str(scene))
        check(v.returncode == 0 and f"warning: phases.settle.cache: the cached bed {bed} is not used: " in v.stderr
              and fragment in v.stderr, f"{what}: validate warns ('{fragment}'), exit 0: exit {v.returncode}: {v.stderr[-500:]}")
        check({s: f.read_bytes() if f.exists() else None for s, f in files(bed).items()} == damaged,
              f"{what}: validate changed the cache")
        p = gf("settle", str(scene))
        said = p.stderr
        check(p.returncode == 0 and f"the cached bed {bed} is not used: " in said and fragment in said and
              "; settling it again" in said and "settled in" in said and "loaded the settled bed" not in said,
              f"{what}: said ('{fragment}'), not used, settled again: exit {p.returncode}: {said[-800:]}")
        check(all(f.read_bytes() == good[s] for s, f in files(bed).items()),
              f"{what}: the bed settled again is the good bed, byte for byte, its .sum and .json with it")
        p = gf("settle", str(scene))
        check(p.returncode == 0 and f"loaded the settled bed {bed}\n" in p.stderr,
              f"{what}: the bed made again loads, checked: {p.stderr[-400:]}")
    # a run from a damaged bed ends where a run from the good bed does
    restore()
    p = gf("run", str(scene), "--out", str(WORK / "run_good"))
    check(p.returncode == 0 and json.loads((WORK / "run_good/bed.json").read_text())["source"] == "cache",
          f"the run from the good bed: exit {p.returncode}: {p.stderr[-500:]}")
    bed.write_bytes(other[0].read_bytes())
    p = gf("run", str(scene), "--out", str(WORK / "run_damaged"))
    check(p.returncode == 0 and "is not used" in p.stderr and
          json.loads((WORK / "run_damaged/bed.json").read_text())["source"] == "settled",
          f"the run from a bed replaced by another seed's settles its own: exit {p.returncode}: {p.stderr[-500:]}")
    check((WORK / "run_good/checkpoint.ckpt").read_bytes() == (WORK / "run_damaged/checkpoint.ckpt").read_bytes(),
          "the run that found a damaged bed ends in the good bed's run's state")
    restore()
    return good


# ---- two processes -------------------------------------------------------------------------

def start(*args, log):
    return subprocess.Popen([GF, *args], cwd=WORK, stdout=subprocess.DEVNULL, stderr=open(log, "w"))


def check_processes(bed, good):
    # two runs at once, one bed to make
    cache = WORK / "beds_two_runs"
    scene = write(edited(LATERAL, "phases.settle.cache", str(cache)))
    a = start("run", str(scene), "--out", str(WORK / "two_a"), log=WORK / "two_a.log")
    b = start("run", str(scene), "--out", str(WORK / "two_b"), log=WORK / "two_b.log")
    ra, rb = a.wait(timeout=300), b.wait(timeout=300)
    la, lb = (WORK / "two_a.log").read_text(), (WORK / "two_b.log").read_text()
    check(ra == 0 and rb == 0, f"two runs of one new bed: exits {ra}, {rb}")
    check(("settled in" in la) + ("settled in" in lb) == 1 and ("loaded the settled bed" in la) + ("loaded the settled bed" in lb) == 1,
          f"one of the two runs settles, the other loads its bed:\n{la[-400:]}\n{lb[-400:]}")
    check(len(beds(cache)) == 1 and not list(cache.glob("*.lock")) and beds(cache)[0].read_bytes() == good[".ckpt"],
          "one bed (the good bed's bytes), no lock left")
    if (WORK / "two_a/checkpoint.ckpt").exists() and (WORK / "two_b/checkpoint.ckpt").exists():
        check((WORK / "two_a/checkpoint.ckpt").read_bytes() == (WORK / "two_b/checkpoint.ckpt").read_bytes(),
              "the two runs end in the same state")
    # two settles of one damaged bed at once: one makes it again, the other loads that
    scene = write(LATERAL)
    bed.write_bytes(good[".ckpt"][: len(good[".ckpt"]) // 3])
    a = start("settle", str(scene), log=WORK / "dmg_a.log")
    b = start("settle", str(scene), log=WORK / "dmg_b.log")
    ra, rb = a.wait(timeout=300), b.wait(timeout=300)
    la, lb = (WORK / "dmg_a.log").read_text(), (WORK / "dmg_b.log").read_text()
    check(ra == 0 and rb == 0 and ("settled in" in la) + ("settled in" in lb) == 1,
          f"two settles of a damaged bed: both exit 0 ({ra}, {rb}), one settles it again:\n{la[-400:]}\n{lb[-400:]}")
    check(bed.read_bytes() == good[".ckpt"] and not list(BEDS.glob("*.lock")), "the bed made again whole, no lock left")
    # a lock left by a process that is gone (this host): taken over
    lock = pathlib.Path(str(bed) + ".lock")
    for f in files(bed).values():
        f.unlink()
    gone = subprocess.Popen(["true"])
    gone.wait()
    lock.write_text(f"{gone.pid} {socket.gethostname()}\n")
    p = gf("settle", str(scene))
    check(p.returncode == 0 and "settled in" in p.stderr and not lock.exists() and bed.read_bytes() == good[".ckpt"],
          f"a stale lock (process {gone.pid}, gone) is taken over: exit {p.returncode}: {p.stderr[-400:]}")
    # a lock held by a live process (1, always alive): waited for, then the bed made
    for f in files(bed).values():
        f.unlink()
    lock.write_text(f"1 {socket.gethostname()}\n")
    log = WORK / "wait.log"
    w = start("settle", str(scene), log=log)
    said = ""
    for _ in range(600):  # at most 60 s for the program to start and say it waits
        said = log.read_text()
        if "waiting for it" in said or w.poll() is not None:
            break
        time.sleep(0.1)
    check("is being made by process 1 on " in said and "waiting for it" in said and w.poll() is None,
          f"a live lock is waited for: {said[-400:]}")
    lock.unlink()
    rc = w.wait(timeout=300)
    said = log.read_text()
    check(rc == 0 and "settled in" in said and bed.read_bytes() == good[".ckpt"],
          f"the lock gone, the waiting process makes the bed: exit {rc}: {said[-400:]}")


def main():
    t0 = time.time()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    bed = check_inputs()
    print(f"bed_cache: the inputs, {time.time() - t0:.1f} s")
    if bed is not None:
        good = check_damage(bed)
        print(f"bed_cache: damaged beds, {time.time() - t0:.1f} s")
        check_processes(bed, good)
    print(f"bed_cache: {time.time() - t0:.1f} s, {len(failures)} failures")
    sys.exit(1 if failures else 0)


main()
