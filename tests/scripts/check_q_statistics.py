#!/usr/bin/env python3
"""Test of scripts/q_statistics.py on discharge streams whose answers are known.

  1. A Poisson stream (rate 20 bodies per unit, mass 1, 400 units, fixed
     seed): the count in a window of length tau has variance 20 tau, so
     sigma_inf = sqrt(20) = 4.47, the Fano factor is 1 at every tau, the
     rate's autocorrelation time is half a bin, and a 3 % error of Q needs
     T = 20 / (0.03 * 20)^2 = 55.6. Tolerances: 25 % on sigma_inf and the run
     length (the plateau averages the last three block lengths with at least
     16 blocks: 31 to 125 blocks, about 8 % standard error, so 25 % is 3
     standard errors), flagged converged; the
     Fano factor within 3 standard errors of 1 at every tau (the standard error
     of a variance from n blocks is sqrt(2/(n-1))); tau_int within 0.05 of
     0.05 (C(k) of white noise is +-1/sqrt(n), n = 4000 bins); sigma_inf from
     tau_int, 2 tau_int var(rate), within 25 % of sqrt(20).
  2. A clockwork stream (one body every 0.05 units): every block holds the
     same count, so sigma(tau) is zero to rounding and the Fano factor < 0.01.
     Catches a sigma that measures the counts' mean instead of their spread.
  2b. A rising stream (Poisson, rate 10 + t/20 from 10 to 30 over 400 units,
     seeded): the block rates of n blocks of length tau spread as the ramp's
     n block means, sample variance 400 (n + 1) / (12 n), plus the Poisson
     part, mean rate / tau, so sigma(tau)^2 = 400 (n + 1) / (12 n) tau + 20
     grows without a plateau. The plateau's log-slope (tau 3.2 .. 12.8) is
     then 0.463, not 0: must be flagged not converged. Tolerances: sigma at
     each tau of the plateau within 3 of the script's standard errors
     (sigma / sqrt(2 (n - 1)), the iid figure, larger than the spread of a
     sample variance dominated by the ramp's fixed part: over 200 seeds,
     measured outside the test, sigma(3.2) = 11.32 +- 0.36 and sigma(12.8) =
     21.35 +- 0.77 against the script's 0.70 and 2.7) of the formula, and the
     log-slope within 0.05 of the formula's (over the same 200 seeds 0.458 +-
     0.009, smallest 0.429: 0.05 is the 0.005 bias and 5 standard
     deviations). Catches a script that says "converged" whatever sigma(tau)
     does (and a log-slope measured on the wrong block lengths).
  3. A folder without discharge.csv: exit status non-zero and a message
     naming the folder.
  4. The figure of the Poisson run is written (a PNG above 20 kB).

Usage: check_q_statistics.py PYTHON SCRIPT OUT_DIR
"""
import json
import math
import pathlib
import random
import subprocess
import sys


def write_run(d, times, t_end):
    d.mkdir(parents=True, exist_ok=True)
    with open(d / "discharge.csv", "w") as f:
        f.write("time,body,kind,mass,orifice,x,y,vx,vy\n")
        for i, t in enumerate(times):
            f.write(f"{t:.17g},{i},disc,1,0,0,0,0,0\n")
    (d / "summary.json").write_text(json.dumps({"time": t_end, "flow_rate": {"total": {"t_begin": 0.0}}}))


def run(python, script, d):
    p = subprocess.run([python, script, str(d), "--no-plot"], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def main():
    python, script, out = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            failures.append(what)

    rng = random.Random(7)
    t, times = 0.0, []
    while True:
        t += rng.expovariate(20.0)
        if t >= 400:
            break
        times.append(t)
    d = out / "poisson"
    write_run(d, times, 400.0)
    rc, text = run(python, script, d)
    print(text)
    check(rc == 0, f"poisson: exit status 0 (got {rc})")
    if rc == 0:
        r = json.loads((d / "q_statistics.json").read_text())
        check(abs(r["Q"] - 20) < 3 * (20 / 400) ** 0.5, f"poisson: Q = {r['Q']:.3f} within 3 standard errors of 20")
        s = r["sigma_inf"]
        check(abs(s - 20 ** 0.5) < 0.25 * 20 ** 0.5, f"poisson: sigma_inf = {s:.3f} within 25 % of sqrt(20) = 4.472")
        T = r["run_length_for_target"]
        check(abs(T - 55.6) < 0.53 * 55.6, f"poisson: run length for 3 % = {T:.1f}, expected 55.6 (+-53 %: "
                                         "the square of sigma's 25 %)")
        check(abs(r["poisson_run_length_for_target"] - 55.6) < 0.1 * 55.6,
              f"poisson: the Poisson estimate {r['poisson_run_length_for_target']:.1f} within 10 % of 55.6")
        fanos = [(b["tau"], b["fano"], 3 * (2 / (b["blocks"] - 1)) ** 0.5) for b in r["block_error"]]
        check(len(fanos) >= 6 and all(abs(f - 1) < tol for _, f, tol in fanos),
              "poisson: Fano factor within 3 standard errors of 1 at every tau: " +
              ", ".join(f"{tau:g}: {f:.2f} (+-{tol:.2f})" for tau, f, tol in fanos))
        check(r["converged"] is True, "poisson: sigma(tau) flagged converged")
        st = r["sigma_from_tau_int"]
        check(abs(st - 20 ** 0.5) < 0.25 * 20 ** 0.5, f"poisson: sigma from tau_int = {st:.3f} within 25 % of 4.472")
        ti = r["autocorrelation"]["tau_int"]
        check(abs(ti - 0.05) < 0.05, f"poisson: tau_int = {ti:.4f} within 0.05 of half a bin (0.05)")

    # the figure: with matplotlib (CI installs python3-matplotlib), a PNG of a
    # real size (an empty or failed plot is a few kB or absent)
    p = subprocess.run([python, script, str(out / "poisson")], capture_output=True, text=True)
    png = out / "poisson" / "figures" / "q_statistics.png"
    check(p.returncode == 0 and png.is_file() and png.stat().st_size > 20000,
          f"poisson: figures/q_statistics.png written ({png.stat().st_size if png.is_file() else 0} bytes; "
          f"exit {p.returncode}{': ' + p.stderr.strip()[-300:] if p.returncode else ''})")

    d = out / "clockwork"
    write_run(d, [0.025 + 0.05 * i for i in range(4000)], 200.0)
    rc, text = run(python, script, d)
    check(rc == 0, f"clockwork: exit status 0 (got {rc})")
    if rc == 0:
        r = json.loads((d / "q_statistics.json").read_text())
        check(abs(r["Q"] - 20) < 1e-9, f"clockwork: Q = {r['Q']} is 20")
        worst = max(b["fano"] for b in r["block_error"])
        check(worst < 0.01, f"clockwork: Fano factor below 0.01 at every tau (largest {worst:.2e})")

    # a rising stream: Poisson of rate 10 + t / 20 by thinning a stream of rate 30
    rng = random.Random(11)
    t, times = 0.0, []
    while True:
        t += rng.expovariate(30.0)
        if t >= 400:
            break
        if rng.random() * 30.0 < 10.0 + t / 20.0:
            times.append(t)
    d = out / "rising"
    write_run(d, times, 400.0)
    rc, text = run(python, script, d)
    print(text)
    check(rc == 0, f"rising: exit status 0 (got {rc})")
    if rc == 0:
        r = json.loads((d / "q_statistics.json").read_text())

        def expected_sigma(tau, n):
            return (400 * (n + 1) / (12 * n) * tau + 20) ** 0.5

        plateau = [b for b in r["block_error"] if b["tau"] in r["sigma_inf_from"]]
        check(len(plateau) == 3, f"rising: three block lengths in the plateau ({r['sigma_inf_from']})")
        for b in plateau:
            e = expected_sigma(b["tau"], b["blocks"])
            check(abs(b["sigma"] - e) < 3 * b["sigma_error"],
                  f"rising: sigma({b['tau']:g}) = {b['sigma']:.2f}, expected {e:.2f} +- 3 x {b['sigma_error']:.2f}")
        lo, hi = plateau[0], plateau[-1]
        slope = (math.log(expected_sigma(hi["tau"], hi["blocks"]) / expected_sigma(lo["tau"], lo["blocks"])) /
                 math.log(hi["tau"] / lo["tau"]))
        check(abs(r["plateau_log_slope"] - slope) < 0.05,
              f"rising: plateau log-slope {r['plateau_log_slope']:.3f}, expected {slope:.3f} +- 0.05")
        check(r["converged"] is False, f"rising: sigma(tau) flagged not converged (converged = {r['converged']})")

    d = out / "no_events"
    d.mkdir(parents=True, exist_ok=True)
    rc, text = run(python, script, d)
    check(rc != 0 and "no discharge.csv" in text and str(d) in text,
          f"no discharge.csv: non-zero exit and a message naming the folder (got {rc}: {text.strip()})")

    if failures:
        sys.exit(f"{len(failures)} check(s) failed")


if __name__ == "__main__":
    main()
