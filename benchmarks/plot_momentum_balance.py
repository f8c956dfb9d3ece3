#!/usr/bin/env python3
"""The figure of docs/accuracy.md, "Momentum balance of the coarse-grained
fields": an SVG (standard library only) from momentum_balance's residual.csv.

    python3 benchmarks/plot_momentum_balance.py [runs/momentum_balance/residual.csv] [runs/momentum_balance/momentum_balance.svg]

Per grid row y, over the row's bulk points: the means of d_j sigma_yj (contact),
rho g = phi, R_y at the grid spacing and at the finer --check_spacing grid,
R_y - d_t p_y (the run's change of momentum, last frame minus first over the run),
and the root mean squares of |R| at both spacings and of the block standard
error of R.
"""
import csv
import math
import sys

src = sys.argv[1] if len(sys.argv) > 1 else "runs/momentum_balance/residual.csv"
dst = sys.argv[2] if len(sys.argv) > 2 else "runs/momentum_balance/momentum_balance.svg"
rows = {}
for r in csv.DictReader(open(src)):
    if r["bulk"] != "1":
        continue
    rows.setdefault(float(r["y"]), []).append({k: float(v) for k, v in r.items()})
ys = sorted(rows)


def mean(y, f):
    v = [f(p) for p in rows[y]]
    return sum(v) / len(v)


def rms(y, f):
    return math.sqrt(mean(y, lambda p: f(p) ** 2))


series = [
    ("d_j sigma_yj (contact)", "#1f77b4", "", lambda y: mean(y, lambda p: p["div_sigma_y"])),
    ("rho g = phi", "#2ca02c", "6,3", lambda y: mean(y, lambda p: -p["rho_g_y"])),
    ("R_y, h = 1", "#d62728", "", lambda y: mean(y, lambda p: p["R_y"])),
    ("R_y, h = 0.5 (same frames)", "#ff7f0e", "", lambda y: mean(y, lambda p: p["R_fine_y"])),
    ("R_y - d_t p_y, h = 1", "#9467bd", "", lambda y: mean(y, lambda p: p["R_y"] - p["dtp_y"])),
    ("rms |R|, h = 1", "#d62728", "2,2", lambda y: rms(y, lambda p: math.hypot(p["R_x"], p["R_y"]))),
    ("rms |R|, h = 0.5", "#ff7f0e", "2,2", lambda y: rms(y, lambda p: math.hypot(p["R_fine_x"], p["R_fine_y"]))),
    ("rms block s.e. of R, h = 1", "#7f7f7f", "2,2", lambda y: rms(y, lambda p: math.hypot(p["se_x"], p["se_y"]))),
]
W, H, L, B, T, Rm = 760, 430, 60, 50, 20, 230
x0, x1 = min(ys), max(ys)
v0, v1 = -0.3, 1.2
X = lambda y: L + (y - x0) / (x1 - x0) * (W - L - Rm)
Y = lambda v: T + (v1 - v) / (v1 - v0) * (H - T - B)
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>']
for v in [-0.2, 0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2]:
    out.append(f'<line x1="{L}" x2="{W - Rm}" y1="{Y(v):.1f}" y2="{Y(v):.1f}" stroke="#ddd"/>')
    out.append(f'<text x="{L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end">{v:g}</text>')
step = 10
for t in range(int(math.ceil(x0 / step)) * step, int(x1) + 1, step):
    out.append(f'<text x="{X(t):.1f}" y="{H - B + 16}" text-anchor="middle">{t}</text>')
out.append(f'<line x1="{L}" x2="{W - Rm}" y1="{Y(0):.1f}" y2="{Y(0):.1f}" stroke="#888"/>')
out.append(f'<text x="{(L + W - Rm) / 2}" y="{H - 12}" text-anchor="middle">height y [d] (bulk rows; row means over x)</text>')
out.append(f'<text x="14" y="{(T + H - B) / 2}" transform="rotate(-90 14 {(T + H - B) / 2})" text-anchor="middle">[rho g]</text>')
for k, (name, col, dash, f) in enumerate(series):
    pts = " ".join(f"{X(y):.1f},{Y(max(v0, min(v1, f(y)))):.1f}" for y in ys)
    d = f' stroke-dasharray="{dash}"' if dash else ""
    out.append(f'<polyline fill="none" stroke="{col}" stroke-width="1.5"{d} points="{pts}"/>')
    ly = T + 14 + 18 * k
    out.append(f'<line x1="{W - Rm + 12}" x2="{W - Rm + 40}" y1="{ly}" y2="{ly}" stroke="{col}" stroke-width="1.5"{d}/>')
    out.append(f'<text x="{W - Rm + 46}" y="{ly + 4}">{name}</text>')
out.append("</svg>")
open(dst, "w").write("\n".join(out) + "\n")
print(f"wrote {dst}: {len(ys)} rows, {sum(len(v) for v in rows.values())} bulk points")
