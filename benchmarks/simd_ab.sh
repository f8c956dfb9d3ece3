#!/usr/bin/env bash
# The A/B of issue 33's SIMD work: bench_step and bench_observers of an old
# and a new revision, each built once per flavour (native: -march=native, the
# release preset's flags; avx2: -march=x86-64-v3, the avx2 preset's; generic:
# GCC's default x86-64, SSE2, the plain-loop backend of detail/simd.hpp, what
# Debian's own packages are built for), run in turn (every binary once, then
# again) on one thread pinned to cpu0 with the same cached beds, on an idle
# machine. Prints per case the median over the rounds of each binary's
# median, the ratios new/old per flavour (native: the target is >= 0.97) and
# each flavour's new against native's new (avx2: the target is >= 0.6), and
# whether the state hashes after the timed steps agree (the same bits: old and
# new native must).
#
#   benchmarks/simd_ab.sh [OLD_REV [NEW_REV]]     (defaults: main, HEAD)
#
# Environment: FLAVOURS ("native avx2"; add generic for the plain loops), ROUNDS (3), STEPS (1000), REPEATS (3), CASES (bench_step's
# five: bed-disc-0,bed-mix-0.5,lateral-disc-0,lateral-mix-0.5,two-mix-0.5),
# FRAMES (11, bench_observers' frames a round), JOBS (1, the build's),
# NATIVE_FLAGS (none: the project's -march=native) and AVX2_FLAGS
# (-march=x86-64-v3): CMAKE_CXX_FLAGS of the two flavours, both revisions
# (e.g. AVX2_FLAGS="-march=x86-64-v3 -fno-trapping-math" NATIVE_FLAGS=-fno-trapping-math:
# docs/architecture.md, "SIMD: one source per kernel"; a WORK of its own for
# each set of flags),
# WORK (build/simd-ab: sources, builds, logs and JSON), CACHE (build/bench-cache,
# bench_step's default: the settled beds, shared with it).
# The beds are settled on first use (minutes each) and cached in CACHE.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
old_rev=${1:-main}
new_rev=${2:-HEAD}
rounds=${ROUNDS:-3}
steps=${STEPS:-1000}
repeats=${REPEATS:-3}
cases=${CASES:-bed-disc-0,bed-mix-0.5,lateral-disc-0,lateral-mix-0.5,two-mix-0.5}
frames=${FRAMES:-11}
jobs=${JOBS:-1}
work=${WORK:-$root/build/simd-ab}
cache=${CACHE:-$root/build/bench-cache}
mkdir -p "$cache" "$work/out"
export OMP_NUM_THREADS=1

build() {  # build REV_NAME REV FLAVOUR
    local name=$1 rev=$2 flavour=$3 src="$work/src-$1" dir="$work/$1-$3"
    if [ ! -d "$src" ]; then
        mkdir -p "$src"
        git archive "$rev" | tar -x -C "$src"
        git rev-parse "$rev" > "$src/REVISION"
    fi
    local flags=(-DCMAKE_BUILD_TYPE=Release -DGRAINFLOW_BUILD_TESTS=OFF -DGRAINFLOW_BUILD_EXAMPLES=OFF
                 -DGRAINFLOW_BUILD_APPS=OFF)
    if [ "$flavour" = avx2 ]; then
        flags+=(-DGRAINFLOW_NATIVE=OFF "-DCMAKE_CXX_FLAGS=${AVX2_FLAGS:--march=x86-64-v3}")
    elif [ "$flavour" = generic ]; then
        flags+=(-DGRAINFLOW_NATIVE=OFF "-DCMAKE_CXX_FLAGS=")
    else
        flags+=("-DCMAKE_CXX_FLAGS=${NATIVE_FLAGS:-}")
    fi
    cmake -S "$src" -B "$dir" "${flags[@]}" > "$work/out/configure-$1-$3.log"
    cmake --build "$dir" --target bench_step bench_observers -j "$jobs" > "$work/out/build-$1-$3.log"
}

flavours=(${FLAVOURS:-native avx2})
binaries=()
for f in "${flavours[@]}"; do
    case $f in native | avx2 | generic) ;; *) echo "simd_ab.sh: FLAVOURS: native, avx2 or generic, got '$f'" >&2; exit 2 ;; esac
    binaries+=("old-$f" "new-$f")
done
for b in "${binaries[@]}"; do
    name=${b%-*}
    flavour=${b#*-}
    rev=$old_rev
    [ "$name" = new ] && rev=$new_rev
    echo "building $b ($rev)"
    build "$name" "$rev" "$flavour"
done
echo "old: $(cat "$work/src-old/REVISION")  new: $(cat "$work/src-new/REVISION")"
grep -m1 "model name" /proc/cpuinfo || true
uptime

for r in $(seq 1 "$rounds"); do
    for b in "${binaries[@]}"; do
        echo "round $r: $b"
        taskset -c 0 "$work/$b/benchmarks/bench_step" --case "$cases" --steps "$steps" --repeats "$repeats" --threads 1 \
            --cache "$cache" --json "$work/out/step-$b-$r.json" > "$work/out/step-$b-$r.log"
        taskset -c 0 "$work/$b/benchmarks/bench_observers" --shape disc --frames "$frames" --rounds 3 --steps "$steps" \
            --cache "$cache" > "$work/out/observers-$b-$r.log"
    done
done

python3 - "$work/out" "$rounds" "${flavours[@]}" <<'EOF'
import json, re, statistics, sys
out, rounds, flavours = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
bins = [f"{a}-{f}" for f in flavours for a in ("old", "new")]
others = [f for f in flavours if f != "native"]
step, hashes = {}, {}
for b in bins:
    for r in range(1, rounds + 1):
        for c in json.load(open(f"{out}/step-{b}-{r}.json"))["cases"]:
            step.setdefault(c["id"], {}).setdefault(b, []).append(c["body_steps_per_second"]["median"])
            hashes.setdefault(c["id"], {}).setdefault(b, set()).add(c["after_timed_steps"]["state_hash"])
obs = {}
for b in bins:
    for r in range(1, rounds + 1):
        text = open(f"{out}/observers-{b}-{r}.log").read()
        m = re.search(r"one frame, grid .*?: ([0-9.]+) ms CPU median", text)
        n = re.search(r"no observer\s+([0-9.]+)", text)
        obs.setdefault("frame ms", {}).setdefault(b, []).append(float(m.group(1)))
        obs.setdefault("step ns/body-step", {}).setdefault(b, []).append(float(n.group(1)))
med = lambda v: statistics.median(v)


def table(data, first, fmt, speed):
    """Each row's median per binary, new/old per flavour and each flavour against native, as speeds
    (speed: the figures are rates; else times, whose ratios are inverted)"""
    sp = (lambda a, b: a / b) if speed else (lambda a, b: b / a)
    print(f"{first:18s}" + "".join(f"{b:>12s}" for b in bins) + "".join(f"  {'new/old ' + f:>14s}" for f in flavours)
          + "".join(f"  {f + '/nat new':>14s}  {f + '/nat old':>14s}" for f in others))
    for row, v in data.items():
        m = {b: med(v[b]) for b in bins}
        print(f"{row:18s}" + "".join(f"{m[b]:12{fmt}}" for b in bins) +
              "".join(f"  {sp(m['new-' + f], m['old-' + f]):14.3f}" for f in flavours) +
              "".join(f"  {sp(m['new-' + f], m['new-native']):14.3f}  {sp(m['old-' + f], m['old-native']):14.3f}"
                      for f in others if "native" in flavours))
    print(f"the same, min and max over the {rounds} rounds (of each round's median):")
    for row, v in data.items():
        print(f"{row:18s}" + "".join(f"  {b} {min(v[b]):{fmt}}..{max(v[b]):{fmt}}" for b in bins))


print(f"\nbench_step, body-steps/s, median of {rounds} rounds (each the median of its repeats):")
table(step, "case", ".3e", True)
print("\nstate hashes after the timed steps (one per binary; the same bits where they agree):")
for case, h in hashes.items():
    print(f"  {case:18s} " + "  ".join(f"{b}={'/'.join(f'{x:016x}' for x in sorted(h[b]))}" for b in bins))
print(f"\nbench_observers (disc bed), CPU time, median of {rounds} rounds (lower is faster; the ratios are speeds):")
table(obs, "figure", ".3f", False)
print("(ratios are speeds: > 1 is faster for the first named)")
EOF
