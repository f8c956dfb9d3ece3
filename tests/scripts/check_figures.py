#!/usr/bin/env python3
"""Checks that the figures plot_run.py made of make_tiny_run's folder show
what they should, from their pixels (tests/scripts/plot_run.cmake).

    check_figures.py RUN_DIR

Every PNG is read back with matplotlib.image.imread. "Coloured" pixels are
those whose channels differ by more than 0.15 (max - min): the white
background, black text, axes and walls, and grey grid lines are not; every
colour of viridis and plasma (the maps' colormaps) and of the data lines is.
The colorbar (a full colormap gradient, which by itself would pass any
colour-count check) lies in the right quarter of the snapshot and the maps, so
the statistics of those figures are taken over the left three quarters.
Exit status 1 with one line per failed check.
"""

import importlib.util
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg
import numpy as np

failures = []


def check(ok, what):
    print("%s: %s" % ("ok  " if ok else "FAIL", what))
    if not ok:
        failures.append(what)


def load(path):
    check(os.path.exists(path), "%s exists" % path)
    if not os.path.exists(path):
        return None
    # a figure with axes and text is tens of kB; an empty or truncated file is not
    check(os.path.getsize(path) > 5000, "%s is %d bytes (> 5000)" % (path, os.path.getsize(path)))
    img = mpimg.imread(path)
    check(img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, "%s is %s pixels" % (path, img.shape))
    return img[..., :3].astype(float)


def coloured(rgb):
    return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 0.15


def frequent_colours(rgb, mask, least):
    """Colours (16 levels a channel) of at least `least` interior pixels of
    mask. Interior: the pixel and its four neighbours have the same colour.
    Anti-aliased edges blend each colour with the background (and arrows with
    the map) into many colours 1 or 2 pixels wide, which this leaves out: a
    one-colour picture gives 1, whatever its outlines."""
    q = np.round(rgb * 15).astype(int)
    codes = q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]
    inner = mask.copy()
    inner[1:-1, 1:-1] &= ((codes[1:-1, 1:-1] == codes[:-2, 1:-1]) & (codes[1:-1, 1:-1] == codes[2:, 1:-1])
                          & (codes[1:-1, 1:-1] == codes[1:-1, :-2]) & (codes[1:-1, 1:-1] == codes[1:-1, 2:]))
    inner[0, :] = inner[-1, :] = inner[:, 0] = inner[:, -1] = False
    _, counts = np.unique(codes[inner], return_counts=True)
    return int((counts >= least).sum())


def near(rgb, colour, tol=0.12):
    return np.abs(rgb - np.array(colour)).max(axis=-1) < tol


def rows_spanned(mask):
    rows = np.nonzero(mask.any(axis=1))[0]
    return (rows[-1] - rows[0] + 1) / mask.shape[0] if len(rows) else 0.0


def load_plot_run():
    """scripts/plot_run.py as a module (beside this file's tests/scripts/)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "plot_run.py")
    spec = importlib.util.spec_from_file_location("plot_run", path)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def read_dump_circles(path):
    with open(path) as f:
        lines = f.read().splitlines()
    n = int(lines[3])
    cols = lines[8].split()[2:]
    data = np.array([l.split() for l in lines[9:9 + n]], dtype=float)
    return {c: data[:, k] for k, c in enumerate(cols)}


def main(run):
    fig = os.path.join(run, "figures")

    # snapshot.png: the last dump's circles, speed-coloured
    img = load(os.path.join(fig, "snapshot.png"))
    if img is not None:
        left = img[:, : int(0.75 * img.shape[1])]
        c = coloured(left)
        frac = c.mean()
        # the bodies: make_tiny_run's 200 bodies (300 circles) cover about half
        # of the view (the bed fills it to y ~ 18 of ~30 at phi ~ 0.8, with
        # the reinserted bodies above), and the view most of the cropped
        # image: 0.39 measured. Below 0.08: the circles are drawn far too
        # small (radii in points, not data units: 0.001) or not at all; above
        # 0.7, they overlap (diameters used as radii) or the background is coloured.
        check(0.08 < frac < 0.7, "snapshot: coloured (body) pixels %.3f of the image, in (0.08, 0.7)" % frac)
        k = frequent_colours(left, c, 25)
        # speed-coloured: the bed at rest is dark, the flow towards the orifice
        # and the reinserted bodies falling on top bright: tens of colours of
        # viridis, each on one body or more (a circle is 700 to 1400 pixels at
        # ~30 pixels per d): 24 measured. One colour for all (speed ignored, a
        # constant column) gives 1.
        check(k >= 8, "snapshot: %d distinct body colours (>= 8)" % k)
        # to scale: the coloured area against the circles' own area. The
        # dump's circles cover sum(pi r^2) of the view's (x, y) extent; the
        # view fills 55 to 85 % of the cropped image, so the coloured fraction
        # over the covered fraction is in (0.4, 1.3) when the radii are in
        # data units (bug: diameters used as radii gives ~4, points ~0.05).
        dumps = sorted(os.listdir(os.path.join(run, "dumps")), key=lambda s: int(s.split(".")[1]))
        a = read_dump_circles(os.path.join(run, "dumps", dumps[-1]))
        x, y, r = a["x"], a["y"], a["radius"]
        # the view of plot_run.py: the container's width (x = +-10 plus the
        # circles beyond it), from the base to 10 % of the width above the top circle
        xw = max(10.0, (x + r).max()) - min(-10.0, (x - r).min())
        yw = (y + r).max() + 0.1 * xw - min(0.0, (y - r).min())
        covered = np.pi * (r ** 2).sum() / (xw * yw)
        check(0.4 < frac / covered < 1.3,
              "snapshot: coloured fraction / circles' area fraction = %.3f / %.3f = %.2f, in (0.4, 1.3)"
              % (frac, covered, frac / covered))

        # the walls and the orifice: make_tiny_run writes summary.json's
        # "walls" as apps/run.hpp does, so the orifice, the gap of W = 14 in
        # the right wall, is drawn as a red dashed line (viridis has no red):
        # 14 d at ~28 pixels per d, ~3 pixels wide, dashed, with the legend's
        # sample: 888 measured. Counted over the whole image: the right wall
        # lies near the left three quarters' edge, and the colorbar has no red.
        # Below 150: no orifice drawn.
        red = (img[..., 0] > 0.8) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
        check(red.sum() > 150, "snapshot: %d pixels of the orifice's red line (> 150)" % red.sum())
        # the orifice from the walls: the gap of the right wall, x = 10 from
        # y = 0.5 to 14.5 (make_tiny_run's silo: bottom 0.5, W = 14), to 1e-9
        # (the segments' end points are those numbers computed in double)
        pr = load_plot_run()
        with open(os.path.join(run, "summary.json")) as f:
            walls = pr.summary_walls(json.load(f))
        gaps = pr.orifice_gaps(walls or [])
        check(len(gaps) == 1 and max(abs(a - b) for a, b in zip(gaps[0], (10, 0.5, 10, 14.5))) < 1e-9,
              "snapshot: the walls' one gap is the orifice x = 10, y = 0.5 .. 14.5 (got %s)" % gaps)
        # the fallback: the same silo's walls from a scene's geometry
        # (docs/scenes.md) are the library's segments, to 1e-9
        top = max(max(w[1], w[3]) for w in walls)
        geo = pr.scene_walls({"geometry": {"silo": "lateral", "half_width": 10, "wall_height": top, "W": 14,
                                           "bottom": 0.5, "side": "right"}})
        key = lambda w: tuple(round(v, 3) for v in w)
        same = (geo is not None and len(geo) == len(walls)
                and max(abs(a - b) for g, w in zip(sorted(geo, key=key), sorted(walls, key=key))
                        for a, b in zip(g, w)) < 1e-9)
        check(same, "snapshot: scene_walls of the tiny silo's geometry = summary.json's walls (%s)" % geo)

    # discharge.png: the staircase (C0 blue) rising, and the fit line (C1
    # orange; the kinds' curves use neither colour)
    img = load(os.path.join(fig, "discharge.png"))
    if img is not None:
        blue = near(img, (0.122, 0.467, 0.706))
        fit = near(img, (1.0, 0.498, 0.055))
        # the curve runs across the axes (~600 px wide, 1.2 px line, plus the
        # steps' risers): thousands of pixels; the legend's sample alone is ~30
        check(blue.sum() > 500, "discharge: %d pixels of the mass curve (> 500)" % blue.sum())
        # it rises from 0 to the discharged mass: spans most of the axes'
        # height (~85 % of the image); a flat or missing curve spans ~0
        check(rows_spanned(blue) > 0.5, "discharge: the curve spans %.2f of the height (> 0.5)" % rows_spanned(blue))
        # the fit line over the window t = 2..6 of 0..6 rises across most of it
        check(fit.sum() > 300, "discharge: %d pixels of the fit line (> 300)" % fit.sum())
        check(rows_spanned(fit) > 0.4, "discharge: the fit line spans %.2f of the height (> 0.4)" % rows_spanned(fit))

    # timeseries.png: four panels of C0 lines
    img = load(os.path.join(fig, "timeseries.png"))
    if img is not None:
        blue = near(img, (0.122, 0.467, 0.706))
        # four curves across ~650 px each: > 4 x 400 (a missing panel curve drops below)
        check(blue.sum() > 1600, "timeseries: %d pixels of curves (> 1600)" % blue.sum())

    # the field maps: a coloured map over the grid with structure
    for name in ("area_fraction", "velocity", "pressure", "shear_stress", "granular_temperature"):
        img = load(os.path.join(fig, "field_%s.png" % name))
        if img is None:
            continue
        left = img[:, : int(0.75 * img.shape[1])]
        c = coloured(left)
        frac = c.mean()
        # the map fills the axes (velocity and T_g are masked, white, only
        # where no frame was valid, above the bed); the axes are ~60 to 80 %
        # of the cropped image. Below 0.3: the map is missing or mostly masked.
        check(frac > 0.3, "field_%s: coloured pixels %.3f of the image (> 0.3)" % (name, frac))
        k = frequent_colours(left, c, 40)
        # a grid of ~20 x 32 cells of ~25 x 25 pixels, with the field varying
        # over the silo (phi from the bed to the empty top, P with depth):
        # 32 to 40 measured. A constant field (all zeros, the wrong column) is 1.
        check(k >= 8, "field_%s: %d distinct colours (>= 8)" % (name, k))

    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    print("all figure checks passed")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.stderr.write("usage: check_figures.py RUN_DIR\n")
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
