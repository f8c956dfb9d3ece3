#!/usr/bin/env bash
# compare.sh: grainflow against LAMMPS on the same scene (benchmarks/README.md).
#
#   benchmarks/lammps/compare.sh [BENCH_STEP] [--quick] [--steps S] [--repeats R]
#                                [--check-steps K] [--out DIR]
#
# BENCH_STEP: a built bench_step (default build/release/benchmarks/bench_step);
# this script builds nothing. The scene is bench_step's bed-disc-0: the settled
# bed of N = 15000 discs in the closed lateral silo (--quick: its N = 3000 bed).
# It runs in the source directory (bench_step's cache build/bench-cache; a
# relative --out DIR is taken from there too).
#   1. bench_step --export-lammps writes the bed as DIR/bed-disc-0.data
#      (default DIR runs/lammps) and, with --lammps-check K, runs K steps
#      (default 1000) from the state that file holds (no contact history);
#   2. LAMMPS (bed.in) runs the same K steps from that file: kinetic energy and
#      mean height of both, and their relative difference;
#   3. R (default 3) alternating repeats of a LAMMPS run and a bench_step run of
#      S steps (default 1000) each, both after S/10 untimed steps, from the same
#      bed: body-steps/s (median, min, max), the ratio grainflow / LAMMPS of the
#      medians and of each repeat's pair of runs.
# One MPI rank, one thread (OMP_NUM_THREADS=1, no accelerator suffix).
#
# It asserts the physics agreement of step 2 and exits with status 3, before
# any timing, when it is worse than the tolerances:
#   --ke-tol X   relative difference of the total kinetic energy; default 1e-12
#                for K <= 1000 check steps, 1e-10 for K <= 10000, and required
#                beyond (the two codes sum forces in different orders, so the
#                difference grows with the steps: measured 5.4e-14 (N = 15000)
#                and 2e-13 (N = 3000) after 1000 steps, 4.6e-11 to 5e-11 (N = 3000)
#                after 10000; the defaults are 5 and 2 times these)
#   --y-tol X    relative difference of the mean height; default 2e-15
#                (measured: equal, and 4e-16 to 5e-16 for N = 3000)
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
bench=$root/build/release/benchmarks/bench_step
quick=()
steps=1000
repeats=3
check_steps=1000
out=runs/lammps
ke_tol=
y_tol=2e-15
while [[ $# -gt 0 ]]; do
    case $1 in
        --quick) quick=(--quick) ;;
        --steps) steps=$2; shift ;;
        --repeats) repeats=$2; shift ;;
        --check-steps) check_steps=$2; shift ;;
        --out) out=$2; shift ;;
        --ke-tol) ke_tol=$2; shift ;;
        --y-tol) y_tol=$2; shift ;;
        -h | --help) awk 'NR > 1 && /^#/{sub(/^# ?/, ""); print; next} NR > 1{exit}' "${BASH_SOURCE[0]}"; exit 0 ;;
        -*) echo "compare.sh: unknown option $1" >&2; exit 2 ;;
        *) bench=$(realpath -m "$1") ;;
    esac
    shift
done
cd "$root"
[[ -x $bench ]] || { echo "compare.sh: no bench_step at $bench (build it first)" >&2; exit 1; }
command -v lmp > /dev/null || { echo "compare.sh: no lmp in PATH" >&2; exit 1; }
command -v jq > /dev/null || { echo "compare.sh: needs jq" >&2; exit 1; }
export OMP_NUM_THREADS=1
mkdir -p "$out"
data=$out/bed-disc-0.data
warm=$((steps / 10 > 1 ? steps / 10 : 1))  # bench_step's untimed steps
ratios=()

lammps() {  # lammps LOG -var ...: one run of bed.in on one rank
    local log=$1
    shift
    lmp -in "$here/bed.in" -var data "$data" "$@" -log "$log" -screen none -nocite
}
thermo_last() {  # the last thermo line of LOG: step atoms ke_trans ke_rot mean_y
    awk '/^ *Step /{on=1; next} /^Loop time/{on=0} on && $1 ~ /^[0-9]+$/ {last=$0} END{print last}' "$1"
}
loop_time() {  # seconds of the last run in LOG ("Loop time of X on 1 procs for S steps with N atoms")
    awk '/^Loop time of/{t=$4} END{print t}' "$1"
}
stats() {  # median min max of the numbers on stdin
    sort -g | awk '{v[NR] = $1} END{m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
                                   printf "%.4g %.4g %.4g\n", m, v[1], v[NR]}'
}
calc() { awk -v a="$1" -v b="$2" "BEGIN{printf \"${3:-%.17g}\", $4}"; }  # calc A B FORMAT EXPR(a, b)
reldiff() { calc "$1" "$2" %.1e '(a > b ? a - b : b - a) / (b < 0 ? -b : b)'; }  # |A - B| / |B|
row() { printf "  %-18s %24s %24s %10s\n" "$1" "$2" "$3" "$(reldiff "$3" "$2")"; }  # row NAME LAMMPS GRAINFLOW

# 1. export and grainflow's check run (its timing part: 1 step, not used)
"$bench" --case bed-disc-0 "${quick[@]}" --export-lammps "$out" --lammps-check "$check_steps" --repeats 1 \
    --steps 1 --json "$out/export.json" > "$out/export.log"
n=$(awk '/ atoms$/{print $1; exit}' "$data")

# 2. LAMMPS' check run
lammps "$out/check.log" -var steps "$check_steps"
read -r _ _ l_ket l_ker l_y <<< "$(thermo_last "$out/check.log")"
read -r g_ket g_ker g_y <<< "$(jq -r '.cases[0].lammps.check | "\(.ke_trans) \(.ke_rot) \(.mean_y)"' "$out/export.json")"

# the physics check: fail before any timing
if [[ -z $ke_tol ]]; then
    if ((check_steps <= 1000)); then ke_tol=1e-12
    elif ((check_steps <= 10000)); then ke_tol=1e-10
    else echo "compare.sh: --check-steps $check_steps > 10000 needs an explicit --ke-tol" >&2; exit 2; fi
fi
ke_diff=$(reldiff "$(calc "$g_ket" "$g_ker" %.17g 'a + b')" "$(calc "$l_ket" "$l_ker" %.17g 'a + b')")
y_diff=$(reldiff "$g_y" "$l_y")
verdict=$(awk -v k="$ke_diff" -v kt="$ke_tol" -v y="$y_diff" -v yt="$y_tol" \
    'BEGIN{print (k + 0 <= kt + 0 && y + 0 <= yt + 0) ? "ok" : "FAIL"}')
echo "physics check after $check_steps steps: kinetic energy rel. diff $ke_diff (tolerance $ke_tol)," \
    "mean y $y_diff (tolerance $y_tol): $verdict" | tee "$out/check.txt" >&2
if [[ $verdict != ok ]]; then
    echo "compare.sh: FAIL: grainflow and LAMMPS disagree beyond the tolerance (logs in $out/)" >&2
    exit 3
fi

# 3. alternating timed runs
: > "$out/lammps_rates"
: > "$out/grainflow_rates"
for ((r = 1; r <= repeats; ++r)); do
    lammps "$out/lammps_$r.log" -var steps "$steps" -var warm "$warm"
    t=$(loop_time "$out/lammps_$r.log")
    l_rate=$(calc "$n" "$steps" %.6g "a * b / $t")
    "$bench" --case bed-disc-0 "${quick[@]}" --repeats 1 --steps "$steps" --json "$out/grainflow_$r.json" \
        > "$out/grainflow_$r.log"
    g_rate=$(jq -r '.cases[0].body_steps_per_second.median' "$out/grainflow_$r.json")
    echo "$l_rate" >> "$out/lammps_rates"
    echo "$g_rate" >> "$out/grainflow_rates"
    ratios+=("$(calc "$g_rate" "$l_rate" %.2f 'a / b')")
    echo "repeat $r/$repeats: LAMMPS $l_rate, grainflow $g_rate body-steps/s" >&2
done
read -r l_med l_min l_max <<< "$(stats < "$out/lammps_rates")"
read -r g_med g_min g_max <<< "$(stats < "$out/grainflow_rates")"
last=$out/lammps_$repeats.log
version=$(sed -n 's/^LAMMPS (\(.*\))$/\1/p' "$last" | head -1)
breakdown=$(awk '/^Loop time/{s=""; sep=""} /^(Pair|Neigh|Comm|Modify|Other) *\|/{s = s sep $1 " " $NF "%"; sep=", "}
                 END{print s}' "$last")  # of the timed run
l_builds=$(awk '/^Neighbor list builds/{b=$NF} END{print b}' "$last")
g_json=$out/grainflow_$repeats.json
read -r _ _ le_ket le_ker le_y <<< "$(thermo_last "$last")"
read -r ge_ket ge_ker ge_y <<< "$(jq -r '.cases[0].after_timed_steps | "\(.ke_trans) \(.ke_rot) \(.mean_y)"' "$g_json")"

{
    echo "grainflow vs LAMMPS, same scene: bed-disc-0, N = $n discs settled in the closed lateral silo"
    echo "  CPU: $(jq -r .cpu "$g_json"); grainflow: GCC $(jq -r .compiler "$g_json"), -O3 -march=native"
    echo "  LAMMPS $version ($(command -v lmp)), 1 MPI rank, OMP_NUM_THREADS=1, no suffix"
    echo "  $repeats alternating repeats of $steps steps, each after $warm untimed steps"
    echo
    printf "  %-10s %14s %12s %12s %13s\n" "" "body-steps/s" "min" "max" "ns/body-step"
    printf "  %-10s %14.4g %12.4g %12.4g %13.1f\n" LAMMPS "$l_med" "$l_min" "$l_max" "$(calc "$l_med" 0 %.6g '1e9 / a')"
    printf "  %-10s %14.4g %12.4g %12.4g %13.1f\n" grainflow "$g_med" "$g_min" "$g_max" "$(calc "$g_med" 0 %.6g '1e9 / a')"
    echo "  ratio grainflow / LAMMPS: $(calc "$g_med" "$l_med" %.2f 'a / b') (medians); per repeat: ${ratios[*]}"
    echo "  LAMMPS, last timed run: $breakdown; $l_builds neighbour-list builds"
    echo "  grainflow, last timed run: $(jq -r '.cases[0].rebuilds' "$g_json") rebuilds," \
        "$(jq -r '.cases[0].pairs_listed' "$g_json") pairs listed"
    echo
    echo "physics: $check_steps steps from the exported state (no contact history) in both"
    printf "  %-18s %24s %24s %10s\n" "" LAMMPS grainflow "rel. diff"
    row "kinetic energy" "$(calc "$l_ket" "$l_ker" %.17g 'a + b')" "$(calc "$g_ket" "$g_ker" %.17g 'a + b')"
    row "  translational" "$l_ket" "$g_ket"
    row "  rotational" "$l_ker" "$g_ker"
    row "mean y" "$l_y" "$g_y"
    echo "end of the last timed runs, $((warm + steps)) steps from the bed (not the same state: grainflow"
    echo "starts from the checkpoint with the settled contact histories, LAMMPS from the data file without)"
    row "kinetic energy" "$(calc "$le_ket" "$le_ker" %.17g 'a + b')" "$(calc "$ge_ket" "$ge_ker" %.17g 'a + b')"
    row "mean y" "$le_y" "$ge_y"
    echo "logs and data in $out/"
} | tee "$out/compare.txt"
