#!/usr/bin/env python3
"""How long must a discharge run for Q to reach a given relative error?

Reads a run folder's discharge.csv (one row per body leaving, io/events.hpp)
and, over the window [--from, end of run]:

  1. the discharge rate binned in bins of --bin time units, its normalised
     autocorrelation C(k) and the integrated autocorrelation time
     tau_int = bin (1/2 + sum_{k=1}^{K} C(k)), K by Sokal's window (the first
     K with K >= 6 tau_int(K)/bin);
  2. the block error of Q against the block length tau: the window cut into
     n = floor(T / tau) blocks, Q_b = mass out in block b / tau, and
     sigma(tau) = std(Q_b) sqrt(tau), which levels off at sigma_inf once tau is
     well beyond the correlation time (Flyvbjerg and Petersen's plateau):
     sigma_inf is its mean over the last three block lengths with >= 16
     blocks, flagged "converged" when its log-slope there is below 0.1
     (otherwise a lower bound; sigma at the longest block length with >= 8
     blocks is then the conservative figure);
  3. the relative error of Q from a run of length T, eps(T) = sigma_inf /
     (Q sqrt(T)), and the run length for a target error (--target, 0.03):
     T = (sigma_inf / (target Q))^2; with the same figure from tau_int,
     sigma_inf^2 = 2 tau_int var(rate) (bin), as a cross-check.

Also the Fano factor of the counts, var(N_tau) / <N_tau>, against tau (1 for
a Poisson stream of independent bodies).

Writes DIR/q_statistics.json and, unless --no-plot, DIR/figures/q_statistics.png.

Usage: scripts/q_statistics.py RUN_DIR [--from T0] [--bin 0.1] [--target 0.03]
"""
import argparse
import csv
import json
import math
import pathlib
import sys


def load_events(run):
    path = pathlib.Path(run) / "discharge.csv"
    if not path.is_file():
        sys.exit(f"q_statistics: no discharge.csv in {run}")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [(float(r["time"]), float(r["mass"])) for r in rows]


def mean(xs):
    return sum(xs) / len(xs)


def var(xs):
    m = mean(xs)
    return sum((x - m) ** 2 for x in xs) / (len(xs) - 1)


def binned(events, t0, t1, width):
    n = int(math.floor((t1 - t0) / width + 1e-9))
    mass = [0.0] * n
    count = [0] * n
    for t, m in events:
        k = int((t - t0) // width)
        if 0 <= k < n:
            mass[k] += m
            count[k] += 1
    return mass, count, n


def autocorrelation(x, kmax):
    m = mean(x)
    d = [v - m for v in x]
    c0 = sum(v * v for v in d) / len(d)
    if c0 <= 1e-300 * max(1.0, m * m):  # a constant rate: no fluctuation to correlate
        return [1.0] + [0.0] * kmax
    return [sum(d[i] * d[i + k] for i in range(len(d) - k)) / (len(d) - k) / c0 for k in range(kmax + 1)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--from", dest="t0", type=float, default=None,
                    help="start of the window (default: summary.json's fit window start)")
    ap.add_argument("--bin", type=float, default=0.1, help="bin of the rate series [sqrt(d/g)]")
    ap.add_argument("--target", type=float, default=0.03, help="relative error asked of Q")
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args()
    run = pathlib.Path(a.run)
    summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").is_file() else {}
    t_end = summary.get("time")
    t0 = a.t0
    if t0 is None:
        t0 = (summary.get("flow_rate", {}).get("total") or {}).get("t_begin", 0.0)
    events = sorted(load_events(run))
    if t_end is None:
        t_end = events[-1][0]
    for name, v in (("--bin", a.bin), ("--target", a.target)):
        if not (v > 0 and math.isfinite(v)):
            sys.exit(f"q_statistics: {name} must be > 0, got {v}")
    T = t_end - t0
    if T < 20 * a.bin:
        sys.exit(f"q_statistics: the window [{t0}, {t_end}] is shorter than 20 bins of {a.bin}")
    mass, count, n = binned(events, t0, t_end, a.bin)
    T = n * a.bin
    rate = [m / a.bin for m in mass]
    Q = sum(mass) / T
    mass_per_body = sum(mass) / max(1, sum(count))

    # 1. autocorrelation, Sokal's window
    kmax = min(n // 4, int(20.0 / a.bin))
    C = autocorrelation(rate, kmax)

    def tau_to(k):  # the integrated autocorrelation time summed to lag k bins, in bins
        return 0.5 + sum(C[1:k + 1])

    K = next((k for k in range(1, kmax + 1) if k >= 6 * tau_to(k)), kmax)
    tau_int = tau_to(K) * a.bin
    # var(Q over T) = var(rate of a bin) 2 tau_int / T, so sigma_inf^2 = 2 tau_int var(rate)
    sigma2_tau = 2 * tau_int * var(rate)
    # 2. block error against tau
    blocks = []
    tau_b = a.bin
    while T / tau_b >= 8:
        m = int(round(tau_b / a.bin))
        nb = n // m
        q = [sum(mass[b * m:(b + 1) * m]) / (m * a.bin) for b in range(nb)]
        c = [sum(count[b * m:(b + 1) * m]) for b in range(nb)]
        s = math.sqrt(var(q) * m * a.bin)
        blocks.append({"tau": m * a.bin, "blocks": nb, "sigma": s,
                       "sigma_error": s / math.sqrt(2 * (nb - 1)),
                       "relative_error_of_Q_over_run": s / math.sqrt(T) / Q,
                       "fano": var(c) / mean(c) if mean(c) > 0 else None})
        tau_b = m * a.bin * 2
    # the plateau: the mean of sigma over the last three block lengths with at
    # least 16 blocks (tau_max / 4 .. tau_max); converged when its log-slope
    # there is small (below). If sigma still grows there, the rate has
    # correlations longer than the run can resolve and sigma_inf (and the run
    # length) is a lower bound.
    usable = [b for b in blocks if b["blocks"] >= 16] or blocks[:1]
    plateau = usable[-3:]
    sigma_inf = mean([b["sigma"] for b in plateau])
    first, last = plateau[0], plateau[-1]
    # the log-slope of sigma over the plateau: 0 for a plateau, 0.5 for a
    # drifting rate; converged below 0.1 (a Poisson stream's is 0 +- 0.1)
    slope = (math.log(last["sigma"] / first["sigma"]) / math.log(last["tau"] / first["tau"])
             if last["tau"] > first["tau"] and first["sigma"] > 0 and last["sigma"] > 0 else 0.0)
    converged = slope < 0.1
    # the conservative figure: sigma at the longest block length with >= 8 blocks
    longest = ([b for b in blocks if b["blocks"] >= 8] or blocks[-1:])[-1]
    # the autocorrelation time, summed up to lags of 1, 5, 10, 20 time units
    # (the rate's C(k) is negative at short lags and has a long positive tail
    # in a silo, so no single window is right), and the one the block error
    # implies, sigma_inf^2 / (2 var(rate))
    tau_at = {}
    for lag in (1, 5, 10, 20):
        k = int(round(lag / a.bin))
        if k <= kmax:
            tau_at[lag] = a.bin * tau_to(k)
    tau_block = sigma_inf ** 2 / (2 * var(rate)) if var(rate) > 0 else 0.0
    out = {
        "run": str(run), "window": [t0, t0 + T], "bin": a.bin, "Q": Q, "bodies": sum(count),
        "mass_per_body": mass_per_body,
        "autocorrelation": {"tau_int": tau_int, "window_bins": K, "tau_int_up_to_lag": tau_at,
                            "tau_from_block_error": tau_block, "C": C[:min(len(C), 201)]},
        "block_error": blocks,
        "sigma_inf": sigma_inf, "sigma_inf_from": [b["tau"] for b in plateau], "converged": converged,
        "plateau_log_slope": slope, "sigma_longest": longest["sigma"], "sigma_longest_tau": longest["tau"],
        "sigma_from_tau_int": math.sqrt(sigma2_tau),
        "relative_error_of_this_run": sigma_inf / math.sqrt(T) / Q,
        "target": a.target,
        "run_length_for_target": (sigma_inf / (a.target * Q)) ** 2,
        "run_length_for_target_from_tau_int": sigma2_tau / (a.target * Q) ** 2,
        "run_length_for_target_conservative": (longest["sigma"] / (a.target * Q)) ** 2,
        "poisson_run_length_for_target": mass_per_body / (Q * a.target ** 2),
    }
    (run / "q_statistics.json").write_text(json.dumps(out, indent=1))
    print(f"{run}: window {t0:g}..{t0 + T:g}, {sum(count)} bodies, Q = {Q:.3f}")
    print(f"  tau_int = {tau_int:.3f} (bin {a.bin}, window {K} bins)")
    print("  tau     blocks  sigma(tau)   Fano")
    for b in blocks:
        print(f"  {b['tau']:7.2f} {b['blocks']:6d}  {b['sigma']:8.3f} +- {b['sigma_error']:.3f}  {b['fano']:.3f}")
    print(f"  sigma_inf = {sigma_inf:.3f} (tau {plateau[0]['tau']:g} .. {plateau[-1]['tau']:g}, "
          f"log-slope {slope:.2f}: {'converged' if converged else 'still growing, a lower bound'}); "
          f"from tau_int: {math.sqrt(sigma2_tau):.3f}; at tau = {longest['tau']:g}: {longest['sigma']:.3f}")
    print("  tau_int summed to lag " + ", ".join(f"{k}: {v:.3f}" for k, v in tau_at.items()) +
          f"; implied by the block error: {tau_block:.3f}")
    print(f"  relative error of Q over this run: {out['relative_error_of_this_run']:.4f}")
    print(f"  run length for {a.target:.0%}: {out['run_length_for_target']:.1f} "
          f"(from sigma at tau = {longest['tau']:g}: {out['run_length_for_target_conservative']:.1f}; "
          f"from tau_int {out['run_length_for_target_from_tau_int']:.1f}; Poisson {out['poisson_run_length_for_target']:.1f})")
    if not a.no_plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ax[0].plot([k * a.bin for k in range(len(C))], C, ".-")
        ax[0].axhline(0, color="k", lw=0.5)
        ax[0].set_xlabel("lag [sqrt(d/g)]")
        ax[0].set_ylabel("C(lag) of the discharge rate")
        ax[0].set_title("tau_int summed to lag " + ", ".join(f"{k}: {v:.2f}" for k, v in tau_at.items()), fontsize=9)
        ax[1].errorbar([b["tau"] for b in blocks], [b["sigma"] for b in blocks],
                       yerr=[b["sigma_error"] for b in blocks], fmt="o-")
        ax[1].axhline(sigma_inf, color="C1", ls="--",
                      label=f"sigma_inf = {sigma_inf:.2f}" + ("" if converged else " (still growing: lower bound)"))
        if not converged:
            ax[1].axhline(longest["sigma"], color="C3", ls=":", label=f"at tau = {longest['tau']:g}: {longest['sigma']:.2f}")
        ax[1].set_xscale("log")
        ax[1].set_xlabel("block length tau [sqrt(d/g)]")
        ax[1].set_ylabel("std(Q_block) sqrt(tau)")
        ax[1].legend()
        need = (f"T = {out['run_length_for_target']:.0f}" if converged else
                f"T = {out['run_length_for_target']:.0f} to {out['run_length_for_target_conservative']:.0f}")
        fig.suptitle(f"{run.name}: Q = {Q:.2f}, {a.target:.0%} needs {need}")
        fig.tight_layout()
        (run / "figures").mkdir(exist_ok=True)
        fig.savefig(run / "figures" / "q_statistics.png", dpi=110)


if __name__ == "__main__":
    main()
