#!/usr/bin/env python3
"""Writes the study's full-size scenes into scenes/study/ (PHYSICS.md section 4):

  lateral_W<W>_xdb<X>.json        the side-wall silo: walls at x = +-50, N = 15000,
                                  orifice W in the right wall from y = 3.5,
                                  W in {25, 30, 35, 40, 45} x X_db in {0, 0.25, 0.5, 0.75, 1}
  two_orifices_L<L>_xdb<X>.json   the two-orifice silo: walls at x = +-75, N = 33750,
                                  two base orifices W = 20 with inner edges L apart,
                                  L in {0, 2.5, 5, 10, 20, 40} x X_db in {0, 0.25, 0.5, 0.75, 1}

Every scene has the study's observers: the region statistics in its regions
(R1, A, B, C; R2), the order parameter in A, B, C (lateral silo, with
dumbbells), the coarse-grained fields on the study's grid. One settled bed
per (silo, X_db) serves every W or L (the walls do not depend on them: the
bed cache, phases.settle.cache). Run one with

  grainflow run scenes/study/lateral_W25_xdb0.50.json --out runs/lateral_W25_xdb0.50

Usage: scripts/make_study_scenes.py [OUT_DIR]   (default: scenes/study next to this script's parent)
"""
import json
import pathlib
import sys

XDB = [0.0, 0.25, 0.5, 0.75, 1.0]
W_LATERAL = [25, 30, 35, 40, 45]
L_TWO = [0, 2.5, 5, 10, 20, 40]

# common to both silos: 100 time units of discharge, the fit (and the
# observers) from the transient rule's 20, snapshots every 5, checkpoints every 10.
# A window of 80 gives Q to about 2 % (discs) and 1.6 % (X_db = 0.5) at W = 25,
# the slowest lateral orifice; 3 % needs 25 to 54 (discs) and 14 to 22 (mixture):
# docs/accuracy.md, "Statistical accuracy of Q" (scripts/q_statistics.py)
PHASES = {"settle": {"threshold": 1e-4, "fill_dt": 2e-4, "cache": "runs/beds"}, "discharge": {"time": 100}}
OUTPUTS = {"timeseries_every": 0.1, "dump_every": 5, "checkpoint_every": 10}
# the fields from the study's 2500 frames over the observers' 80 time units: a
# frame every 0.032. Frames 0.01 apart give no smaller error: the fields'
# point series are correlated over 0.36 to 1.2 time units, and block errors of
# frames 0.04 apart match those of 0.01 to 1 % (docs/accuracy.md, "How often
# to sample the fields"; benchmarks/sampling_interval.cpp)
CG_EVERY = 0.032


def lateral(W, xdb):
    observers = {"region_stats": {"study_regions": True}, "coarse_grain": {"spacing": 1.0, "sample_every": CG_EVERY}}
    if xdb > 0:
        observers["order_parameter"] = {"study_regions": True}
    return {
        "$comment": f"The study's side-wall silo (PHYSICS.md section 4): W = {W}, X_db = {xdb}. "
                    "Made by scripts/make_study_scenes.py.",
        "geometry": {"silo": "lateral", "half_width": 50, "W": W, "bottom": 3.5},
        "particles": {"N": 15000, "X_db": xdb, "seed": 1, "fill": "random"},
        "phases": PHASES,
        "observers": observers,
        "outputs": OUTPUTS,
        "threads": 2,
    }


def two_orifices(L, xdb):
    return {
        "$comment": f"The study's two-orifice silo (PHYSICS.md section 4): W = 20, L = {L}, X_db = {xdb}. "
                    "Made by scripts/make_study_scenes.py.",
        "geometry": {"silo": "base_orifices", "half_width": 75, "W": 20, "L": L},
        "particles": {"N": 33750, "X_db": xdb, "seed": 1, "fill": "random"},
        "phases": PHASES,
        "observers": {"region_stats": {"study_regions": True}, "coarse_grain": {"spacing": 1.0, "sample_every": CG_EVERY}},
        "outputs": OUTPUTS,
        "threads": 2,
    }


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else root / "scenes" / "study"
    out.mkdir(parents=True, exist_ok=True)
    written = 0
    for xdb in XDB:
        for W in W_LATERAL:
            (out / f"lateral_W{W}_xdb{xdb:.2f}.json").write_text(json.dumps(lateral(W, xdb), indent=2) + "\n")
            written += 1
        for L in L_TWO:
            (out / f"two_orifices_L{L:g}_xdb{xdb:.2f}.json").write_text(
                json.dumps(two_orifices(L, xdb), indent=2) + "\n")
            written += 1
    print(f"wrote {written} scenes into {out}")


if __name__ == "__main__":
    main()
