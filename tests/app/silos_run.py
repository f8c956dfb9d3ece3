#!/usr/bin/env python3
"""Every silo through the grainflow program: `run`, and `run --stop-at` then
`resume`, against the uninterrupted run, bit for bit.

Tiny scenes (tests/app/tiny.json's 300 bodies, 5 to 6 time units) of each
silo the program compiles: the side-wall silo with the orifice in the right
wall and in the left wall, two base orifices, a hopper (stopped twice, once
between its periodic checkpoints and once on one), and polydisperse discs.
For each:

  * the straight run exits 0, is complete, names its silo and shape, and its
    bodies leave where the silo's orifices are (discharge.csv);
  * `run --stop-at T` exits 0 with a partial summary at T's step, a checkpoint
    and no half-written one; `resume` (possibly with another --stop-at) ends
    in the state of the straight run: the final checkpoint's bytes, the time
    series, the discharge events, the fields, and the summary's flow rate,
    observers and discharged mass, all equal (the program's wall times and
    the bed's source aside).

The stops are at step counts, not wall-clock times, so the test does the
same thing on any machine. The interrupted runs load the bed the straight run
settled (one bed cache in the work folder).

Usage: silos_run.py GRAINFLOW TINY_JSON WORK_DIR
"""
import csv
import json
import math
import pathlib
import shutil
import subprocess
import sys
import time

GF = str(pathlib.Path(sys.argv[1]).resolve())
TINY, WORK = (pathlib.Path(a).resolve() for a in sys.argv[2:4])
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)
    return cond


def gf(*args):
    p = subprocess.run([GF, *args], cwd=WORK, capture_output=True, text=True, timeout=300)
    return p


def tiny(edit):
    j = json.loads(TINY.read_text())
    j["$comment"] = "tests/app/silos_run.py"
    j["phases"]["settle"]["cache"] = str(WORK / "beds")
    edit(j)
    return j


def set_geometry(geometry):
    def edit(j):
        j["geometry"] = geometry
    return edit


def events(d):
    with open(d / "discharge.csv") as f:
        return [{k: v if k == "kind" else float(v) for k, v in r.items()} for r in csv.DictReader(f)]


# Each scene: its silo's edit of tiny.json, the stops, and what its events must show.
HW = 12  # tiny.json's half width
SCENES = {
    "lateral_right": dict(edit=lambda j: None, stops=[2.3], silo="lateral_orifice", shape="mixture"),
    "lateral_left": dict(edit=lambda j: j["geometry"].update(side="left"), stops=[2.3],
                         silo="lateral_orifice", shape="mixture"),
    # two orifices of 4 with 4 between them: [-6, -2] and [2, 6]
    "base_orifices": dict(edit=set_geometry({"silo": "base_orifices", "half_width": HW, "W": 4, "L": 4}), stops=[2.3],
                          silo="base_orifices", shape="mixture"),
    # a periodic checkpoint every time unit: stopped between two (t = 1.5) and on one (t = 3)
    "hopper": dict(edit=lambda j: (set_geometry({"silo": "hopper", "half_width": HW, "W": 5})(j),
                                   j["outputs"].update(checkpoint_every=1)),
                   stops=[1.5, 3.0], silo="hopper", shape="mixture"),
    # discs of scale 1 +- 0.15 (gaussian, cut at 2 spreads): masses pi/2 s^2 over [0.7, 1.3]^2
    "polydisperse": dict(edit=lambda j: (j["particles"].update(X_db=0, sizes={"distribution": "gaussian", "spread": 0.15}),
                                         j["observers"].pop("order_parameter")),
                         stops=[2.3], silo="lateral_orifice", shape="disc"),
}


def where_they_leave(name, evs, scene):
    """The discharge events against the silo's orifices (the event is recorded when the body is outside)."""
    g = scene["geometry"]
    xs, ys = [e["x"] for e in evs], [e["y"] for e in evs]
    # a body is counted once its circles are all outside: its centre past the wall line by at least a radius
    if name == "lateral_right":
        check(min(xs) > HW, f"{name}: every body leaves through the right wall (x > {HW}), x from {min(xs)}")
        check(max(ys) < g["bottom"] + g["W"] + 2, f"{name}: ... through the orifice (y < bottom + W + 2), y up to {max(ys)}")
    elif name == "lateral_left":
        check(max(xs) < -HW, f"{name}: every body leaves through the left wall (x < -{HW}), x up to {max(xs)}")
        check(max(ys) < g["bottom"] + g["W"] + 2, f"{name}: ... through the orifice (y < bottom + W + 2), y up to {max(ys)}")
    elif name == "base_orifices":
        check(max(ys) < 0, f"{name}: every body leaves through the base (y < 0), y up to {max(ys)}")
        by = {0: [], 1: []}
        for e in evs:
            by.setdefault(int(e["orifice"]), []).append(e["x"])
        check(set(by) == {0, 1} and by[0] and by[1], f"{name}: bodies leave through both orifices: {[(k, len(v)) for k, v in by.items()]}")
        # within a body's size (1.5) of its orifice: [-6, -2] and [2, 6]
        check(all(-7.5 < x < -0.5 for x in by[0]) and all(0.5 < x < 7.5 for x in by[1]),
              f"{name}: orifice 0 at x in [-6, -2], 1 in [2, 6]: x {min(by[0])}..{max(by[0])}, {min(by[1])}..{max(by[1])}")
    elif name == "hopper":
        check(max(ys) < 0 and max(abs(x) for x in xs) < 2.5 + 1.5,
              f"{name}: every body leaves through the orifice (y < 0, |x| < W/2 + 1.5): y up to {max(ys)}, "
              f"|x| up to {max(abs(x) for x in xs)}")
    elif name == "polydisperse":
        masses = sorted({int(e["body"]): e["mass"] for e in evs}.values())  # (a body reinserted and out again: once)
        lo, hi = math.pi / 2 * 0.7 ** 2, math.pi / 2 * 1.3 ** 2
        check(lo <= masses[0] and masses[-1] <= hi, f"{name}: masses in [pi/2 0.7^2, pi/2 1.3^2], got {masses[0]}..{masses[-1]}")
        # at spread 0.15, 20 bodies of one size would be a fill that ignored the distribution
        check(len(set(masses)) == len(masses), f"{name}: every discharged body its own size: {len(set(masses))} of {len(masses)}")


def compare(a, b, what):
    for f in ("checkpoint.ckpt", "timeseries.csv", "discharge.csv", "fields.csv"):
        if (a / f).exists() or (b / f).exists():
            check((a / f).exists() and (b / f).exists() and (a / f).read_bytes() == (b / f).read_bytes(),
                  f"{what}: {f} differs from the uninterrupted run's")
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for k in ("flow_rate", "observers", "discharged", "time", "steps", "complete", "walls", "simulation"):
        check(sa[k] == sb[k], f"{what}: summary.json's {k} differs: {json.dumps(sa[k])[:300]} against {json.dumps(sb[k])[:300]}")
    check(sa["flow_rate"]["total"]["Q"] == sb["flow_rate"]["total"]["Q"], f"{what}: Q differs")


def main():
    t0 = time.time()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    for name, s in SCENES.items():
        t1 = time.time()
        scene = tiny(s["edit"])
        f = WORK / f"{name}.json"
        f.write_text(json.dumps(scene, indent=1))
        straight, parts = WORK / name / "straight", WORK / name / "stopped"
        p = gf("run", str(f), "--out", str(straight))
        if not check(p.returncode == 0, f"{name}: the straight run exits {p.returncode}: {p.stderr[-1500:]}"):
            continue
        sm = json.loads((straight / "summary.json").read_text())
        check(sm["complete"] and sm["simulation"]["silo"] == s["silo"] and sm["simulation"]["shape"] == s["shape"],
              f"{name}: complete, silo {s['silo']}, shape {s['shape']}: {sm['complete']}, {sm['simulation']}")
        check(json.loads((straight / "bed.json").read_text())["source"] == "settled", f"{name}: the straight run settles its bed")
        evs = events(straight)
        # W = 10 in a silo 24 wide gave 14 events, the smaller orifices here fewer: at least 5 make the checks mean something
        if check(len(evs) >= 5, f"{name}: {len(evs)} bodies discharged, at least 5"):
            where_they_leave(name, evs, scene)
        total = round(scene["phases"]["discharge"]["time"] / 1e-4)
        for k, stop in enumerate(s["stops"]):
            args = (["run", str(f), "--out", str(parts)] if k == 0 else ["resume", str(parts)]) + ["--stop-at", str(stop)]
            p = gf(*args)
            if not check(p.returncode == 0, f"{name}: {' '.join(args[:1])} --stop-at {stop} exits {p.returncode}: {p.stderr[-1500:]}"):
                break
            part = json.loads((parts / "summary.json").read_text())
            check(not part["complete"] and part["steps"] == round(stop / 1e-4) < total,
                  f"{name}: stopped at step {round(stop / 1e-4)}, incomplete: steps {part['steps']}, complete {part['complete']}")
            # (t is the step count times dt, summed: 2.3000000000000003 for 23000 steps)
            check("stopped at t = " in p.stderr and f" (step {round(stop / 1e-4)}, --stop-at {stop:g}); checkpoint" in p.stderr,
                  f"{name}: the stop is said: {p.stderr[-400:]}")
            check((parts / "checkpoint.ckpt").exists() and (parts / "checkpoint.state").exists() and
                  not (parts / "checkpoint.ckpt.next").exists(), f"{name}: a whole checkpoint pair at the stop")
            if k == 0:
                check(json.loads((parts / "bed.json").read_text())["source"] == "cache",
                      f"{name}: the interrupted run loads the straight run's bed")
        else:
            p = gf("resume", str(parts))
            if check(p.returncode == 0 and "resuming" in p.stderr, f"{name}: resume exits {p.returncode}: {p.stderr[-1500:]}"):
                compare(straight, parts, f"{name} stopped at {s['stops']} and resumed")
        print(f"{name}: {time.time() - t1:.1f} s")
    # a stop at or beyond the end runs to the end; a folder already past the stop stops at once, unchanged
    f = WORK / "lateral_right.json"
    p = gf("run", str(f), "--out", str(WORK / "beyond"), "--stop-at", "6")
    check(p.returncode == 0 and json.loads((WORK / "beyond/summary.json").read_text())["complete"],
          f"--stop-at 6 (the end): a complete run: exit {p.returncode}")
    compare(WORK / "lateral_right/straight", WORK / "beyond", "--stop-at at the end")
    p = gf("run", str(f), "--out", str(WORK / "past"), "--stop-at", "3")
    before = (WORK / "past/checkpoint.ckpt").read_bytes()
    p = gf("resume", str(WORK / "past"), "--stop-at", "2")
    check(p.returncode == 0 and (WORK / "past/checkpoint.ckpt").read_bytes() == before and
          json.loads((WORK / "past/summary.json").read_text())["steps"] == 30000,
          f"resume --stop-at 2 of a folder stopped at 3: stops at once, the checkpoint unchanged: exit {p.returncode}")
    p = gf("run", str(f), "--out", str(WORK / "neg"), "--stop-at", "-1")
    check(p.returncode == 2 and not (WORK / "neg").exists(), f"--stop-at -1: exit 2, nothing written: exit {p.returncode}")
    print(f"silos_run: {time.time() - t0:.1f} s, {len(failures)} failures")
    sys.exit(1 if failures else 0)


main()
