#!/usr/bin/env bash
# compare.sh: grainflow against LAMMPS on the same scene (benchmarks/README.md).
#
#   benchmarks/lammps/compare.sh [BENCH_STEP] [--quick] [--steps S] [--repeats R]
#                                [--check-steps K] [--out DIR]
#
# BENCH_STEP: a built bench_step (default build/release/benchmarks/bench_step);
# this script builds nothing. The scene is bench_step's bed-disc-0: the settled
# bed of N = 15000 discs in the closed lateral silo (--quick: its N = 3000 bed).
#   1. bench_step --export-lammps writes the bed as DIR/bed-disc-0.data
#      (default DIR runs/lammps) and, with --lammps-check K, runs K steps
#      (default 1000) from that bed at rest with no contact history;
#   2. LAMMPS (bed.in, -var rest 1) runs the same K steps: kinetic energy and
#      mean height of both, and their relative difference;
#   3. R (default 3) alternating repeats of a LAMMPS run and a bench_step run of
#      S steps (default 1000) each, both after S/10 untimed steps, from the same
#      bed: body-steps/s (median, min, max) and the ratio grainflow / LAMMPS.
# One MPI rank, one thread (OMP_NUM_THREADS=1, no accelerator suffix).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
bench=build/release/benchmarks/bench_step
quick=()
steps=1000
repeats=3
check_steps=1000
out=runs/lammps
while [[ $# -gt 0 ]]; do
    case $1 in
        --quick) quick=(--quick) ;;
        --steps) steps=$2; shift ;;
        --repeats) repeats=$2; shift ;;
        --check-steps) check_steps=$2; shift ;;
        --out) out=$2; shift ;;
        -h | --help) sed -n '2,21p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "compare.sh: unknown option $1" >&2; exit 2 ;;
        *) bench=$1 ;;
    esac
    shift
done
bench=$(realpath "$bench")
cd "$root"  # bench_step's checkpoint cache is build/bench-cache, relative to the source directory
[[ -x $bench ]] || { echo "compare.sh: no bench_step at $bench (build it first)" >&2; exit 1; }
command -v lmp > /dev/null || { echo "compare.sh: no lmp in PATH" >&2; exit 1; }
command -v jq > /dev/null || { echo "compare.sh: needs jq" >&2; exit 1; }
export OMP_NUM_THREADS=1
mkdir -p "$out"
data=$out/bed-disc-0.data
warm=$((steps / 10 > 1 ? steps / 10 : 1))  # bench_step's untimed steps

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
    sort -g | awk '{v[NR]=$1} END{m = NR % 2 ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2; printf "%.4g %.4g %.4g\n", m, v[1], v[NR]}'
}
reldiff() { awk -v a="$1" -v b="$2" 'BEGIN{d = a - b; if (d < 0) d = -d; s = b < 0 ? -b : b; printf "%.2e", s > 0 ? d / s : d}'; }

# 1. export and grainflow's check run (its timing part: 1 step, not used)
"$bench" --case bed-disc-0 "${quick[@]}" --export-lammps "$out" --lammps-check "$check_steps" --repeats 1 \
    --steps 1 --json "$out/export.json" > "$out/export.log"
n=$(awk '/ atoms$/{print $1; exit}' "$data")

# 2. LAMMPS' check run
lammps "$out/check.log" -var steps "$check_steps" -var rest 1
read -r _ _ l_ket l_ker l_y <<< "$(thermo_last "$out/check.log")"
g=$(jq -r '.cases[0].lammps.check | "\(.ke_trans) \(.ke_rot) \(.mean_y)"' "$out/export.json")
read -r g_ket g_ker g_y <<< "$g"
l_ke=$(awk -v a="$l_ket" -v b="$l_ker" 'BEGIN{printf "%.17g", a + b}')
g_ke=$(awk -v a="$g_ket" -v b="$g_ker" 'BEGIN{printf "%.17g", a + b}')

# 3. alternating timed runs
: > "$out/lammps_rates"
: > "$out/grainflow_rates"
for ((r = 1; r <= repeats; ++r)); do
    lammps "$out/lammps_$r.log" -var steps "$steps" -var warm "$warm"
    t=$(loop_time "$out/lammps_$r.log")
    awk -v n="$n" -v s="$steps" -v t="$t" 'BEGIN{printf "%.6g\n", n * s / t}' >> "$out/lammps_rates"
    "$bench" --case bed-disc-0 "${quick[@]}" --repeats 1 --steps "$steps" --json "$out/grainflow_$r.json" \
        > "$out/grainflow_$r.log"
    jq -r '.cases[0].body_steps_per_second.median' "$out/grainflow_$r.json" >> "$out/grainflow_rates"
    echo "repeat $r/$repeats: LAMMPS $(tail -1 "$out/lammps_rates"), grainflow $(tail -1 "$out/grainflow_rates") body-steps/s" >&2
done
read -r l_med l_min l_max <<< "$(stats < "$out/lammps_rates")"
read -r g_med g_min g_max <<< "$(stats < "$out/grainflow_rates")"
last=$out/lammps_$repeats.log
version=$(sed -n 's/^LAMMPS (\(.*\))$/\1/p' "$last" | head -1)
breakdown=$(awk '/^(Pair|Neigh|Comm|Modify|Other) *\|/{printf "%s%s %s%%", sep, $1, $NF; sep=", "}' "$last")
l_builds=$(awk '/^Neighbor list builds/{b=$NF} END{print b}' "$last")
g_json=$out/grainflow_$repeats.json
read -r _ _ le_ket le_ker le_y <<< "$(thermo_last "$last")"
ge=$(jq -r '.cases[0].after_timed_steps | "\(.ke_trans) \(.ke_rot) \(.mean_y)"' "$g_json")
read -r ge_ket ge_ker ge_y <<< "$ge"

{
    echo "grainflow vs LAMMPS, same scene: bed-disc-0, N = $n discs settled in the closed lateral silo"
    echo "  CPU: $(jq -r .cpu "$g_json"); grainflow: GCC $(jq -r .compiler "$g_json") (-O3 -march=native)"
    echo "  LAMMPS $version, $(command -v lmp), 1 MPI rank, OMP_NUM_THREADS=1, no suffix"
    echo "  $repeats alternating repeats of $steps steps, each after $warm untimed steps"
    echo
    printf "%-10s %14s %14s %14s %12s\n" "" "body-steps/s" "min" "max" "ns/body-step"
    printf "%-10s %14.4g %14.4g %14.4g %12.1f\n" LAMMPS "$l_med" "$l_min" "$l_max" "$(awk -v v="$l_med" 'BEGIN{print 1e9 / v}')"
    printf "%-10s %14.4g %14.4g %14.4g %12.1f\n" grainflow "$g_med" "$g_min" "$g_max" "$(awk -v v="$g_med" 'BEGIN{print 1e9 / v}')"
    echo "ratio grainflow / LAMMPS (medians): $(awk -v a="$g_med" -v b="$l_med" 'BEGIN{printf "%.2f", a / b}')"
    echo "  LAMMPS, last repeat: $breakdown; $l_builds neighbour-list builds;" \
        "grainflow: $(jq -r '.cases[0].rebuilds' "$g_json") rebuilds, $(jq -r '.cases[0].pairs_listed' "$g_json") pairs listed"
    echo
    echo "physics: $check_steps steps from the exported bed at rest, no contact history"
    printf "  %-22s %24s %24s %10s\n" "" LAMMPS grainflow "rel. diff"
    printf "  %-22s %24s %24s %10s\n" "kinetic energy" "$l_ke" "$g_ke" "$(reldiff "$g_ke" "$l_ke")"
    printf "  %-22s %24s %24s %10s\n" "  translational" "$l_ket" "$g_ket" "$(reldiff "$g_ket" "$l_ket")"
    printf "  %-22s %24s %24s %10s\n" "  rotational" "$l_ker" "$g_ker" "$(reldiff "$g_ker" "$l_ker")"
    printf "  %-22s %24s %24s %10s\n" "mean y" "$l_y" "$g_y" "$(reldiff "$g_y" "$l_y")"
    echo "end of the last timed runs ($((warm + steps)) steps from the bed as settled; grainflow kept the"
    echo "settled contact histories, LAMMPS started without them: not the same state)"
    printf "  %-22s %24s %24s %10s\n" "kinetic energy" \
        "$(awk -v a="$le_ket" -v b="$le_ker" 'BEGIN{printf "%.17g", a + b}')" \
        "$(awk -v a="$ge_ket" -v b="$ge_ker" 'BEGIN{printf "%.17g", a + b}')" \
        "$(reldiff "$(awk -v a="$ge_ket" -v b="$ge_ker" 'BEGIN{printf "%.17g", a + b}')" \
            "$(awk -v a="$le_ket" -v b="$le_ker" 'BEGIN{printf "%.17g", a + b}')")"
    printf "  %-22s %24s %24s %10s\n" "mean y" "$le_y" "$ge_y" "$(reldiff "$ge_y" "$le_y")"
    echo "logs and data in $out/"
} | tee "$out/compare.txt"
