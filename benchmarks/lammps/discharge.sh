#!/usr/bin/env bash
# discharge.sh: grainflow against LAMMPS on the study's discharges (benchmarks/README.md).
#
#   benchmarks/lammps/discharge.sh [BENCH_STEP] [--scenes LIST] [--procs "1 2"]
#       [--from warm|bed] [--warmup T] [--chunk K] [--warm-chunks W] [--blocks B]
#       [--block-chunks C] [--repeats R] [--native DIR] [--avx2 BENCH_STEP] [--cache DIR] [--out DIR]
#
# Scenes (--scenes, comma-separated; default all three):
#   lateral-disc-0   lateral discharge, N = 15000, W = 25, X_db = 0 (shape::Disc)
#   lateral-mix-0.5  the same at X_db = 0.5 (shape::Mixture; dumbbells: fix rigid/small)
#   two-mix-0.5      two base orifices W = 20, L = 10, N = 33750, X_db = 0.5
# Both codes start from the same state, exported by `bench_step --export-lammps`
# as DIR/<scene>.data with the open silo's walls as DIR/<scene>.scene:
#   --from warm (default): grainflow's discharge T time units after the opening
#       of the settled bed (T = --warmup, default 2; bench_step caches it), with
#       grainflow's reinsertion band. LAMMPS runs W chunks of K steps untimed
#       (default 2 x 200: it starts with no contact history), grainflow none more.
#   --from bed: the settled bed itself, as the issue asks for the flow rates:
#       each code opens it and runs its own warm-up of T (LAMMPS: T / (K dt) chunks).
# Then B blocks (default 5) of C x K steps (default 5 x 200 = 0.1 time units
# each): the timed part, and the flow rate's blocks.
# LAMMPS: discharge.in, reinsertion by reinsert.py between runs of K steps.
# grainflow: bench_step --case <scene> --warmup T --repeats B --steps (C K).
# Each of R rounds (default 1) runs, for each process count P of --procs
# (default "1 2"): Debian's LAMMPS on P MPI ranks (mpirun -np P; P = 1 without
# mpirun), grainflow on P threads (--threads P), the LAMMPS of
# build_native.sh on P ranks when DIR/bin/lmp exists (--native, default
# /work/lammps-native), and with --avx2 a second bench_step, the build of a CPU
# without AVX-512 (`cmake --preset avx2 && cmake --build --preset avx2 --target
# bench_step`: build/avx2/benchmarks/bench_step), on P threads: what a
# researcher's AVX2 workstation gets against Debian's LAMMPS (itself a generic
# x86-64 build). It prints body-steps/s of each (LAMMPS: bodies x timed
# steps / the sum of the timed runs' "Loop time"; the setups between runs and the
# Python reinsertion calls are not in it and are printed apart as "+overhead"),
# the ratios grainflow / LAMMPS, and both flow rates Q (bodies per time unit,
# mean of the B blocks +- their standard error).
# The defaults finish in a few minutes on an idle 2-core machine (the first run
# of a scene adds grainflow's warm-up, then cached); for figures, e.g.
# --blocks 5 --block-chunks 25 --repeats 3 (5 blocks of 0.5 time units), and for
# the flow rates from the settled bed --from bed --warmup 5 --block-chunks 50.
# Without `lmp` on PATH it says so and skips LAMMPS. It is a benchmark, not CI.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
bench=$root/build/release/benchmarks/bench_step
scenes=lateral-disc-0,lateral-mix-0.5,two-mix-0.5
procs="1 2"
chunk=200
from=warm
warmup=2
warm_chunks=
blocks=5
block_chunks=5
repeats=1
native=/work/lammps-native
avx2=
cache=build/bench-cache
out=runs/lammps-discharge
while [[ $# -gt 0 ]]; do
    case $1 in
        --scenes) scenes=$2; shift ;;
        --procs) procs=$2; shift ;;
        --chunk) chunk=$2; shift ;;
        --from) from=$2; shift ;;
        --warmup) warmup=$2; shift ;;
        --warm-chunks) warm_chunks=$2; shift ;;
        --blocks) blocks=$2; shift ;;
        --block-chunks) block_chunks=$2; shift ;;
        --repeats) repeats=$2; shift ;;
        --native) native=$2; shift ;;
        --avx2) avx2=$(realpath -m "$2"); shift ;;
        --cache) cache=$2; shift ;;
        --out) out=$2; shift ;;
        -h | --help) awk 'NR > 1 && /^#/{sub(/^# ?/, ""); print; next} NR > 1{exit}' "${BASH_SOURCE[0]}"; exit 0 ;;
        -*) echo "discharge.sh: unknown option $1" >&2; exit 2 ;;
        *) bench=$(realpath -m "$1") ;;
    esac
    shift
done
[[ $from == warm || $from == bed ]] || { echo "discharge.sh: --from must be warm or bed, got '$from'" >&2; exit 2; }
awk -v t="$warmup" 'BEGIN{exit !(t + 0 > 0)}' || { echo "discharge.sh: --warmup must be > 0 time units, got '$warmup'" >&2; exit 2; }
dt=1e-4
if [[ -z $warm_chunks ]]; then
    if [[ $from == warm ]]; then warm_chunks=2
    else warm_chunks=$(awk -v t="$warmup" -v k="$chunk" -v dt=$dt 'BEGIN{n = t / (k * dt); printf "%d", (n == int(n)) ? n : int(n) + 1}'); fi
fi
for v in chunk warm_chunks blocks block_chunks repeats; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || { echo "discharge.sh: --${v//_/-} must be a positive integer, got '${!v}'" >&2; exit 2; }
done
((blocks >= 2)) || { echo "discharge.sh: --blocks must be >= 2 (the flow rate's block error), got $blocks" >&2; exit 2; }
cd "$root"
[[ -x $bench ]] || { echo "discharge.sh: no bench_step at $bench (build it first)" >&2; exit 1; }
[[ -z $avx2 || -x $avx2 ]] || { echo "discharge.sh: --avx2: no bench_step at $avx2 (build the avx2 preset's first)" >&2; exit 1; }
command -v jq > /dev/null || { echo "discharge.sh: needs jq" >&2; exit 1; }
lmp_debian=$(command -v lmp || true)
[[ -n $lmp_debian ]] || echo "discharge.sh: no lmp on PATH (Debian's lammps package): LAMMPS runs skipped" >&2
if ! /usr/bin/python3 -c 'import lammps, numpy' 2> /dev/null; then
    echo "discharge.sh: reinsert.py needs Debian's python3-lammps and python3-numpy: LAMMPS runs skipped" >&2
    lmp_debian=
fi
lmp_native=
if [[ -x $native/bin/lmp && -n $lmp_debian ]]; then lmp_native=$native/bin/lmp
else echo "discharge.sh: no native LAMMPS at $native/bin/lmp (build_native.sh): that column skipped" >&2; fi
has_mpirun=1
command -v mpirun > /dev/null || has_mpirun=0
export OMP_NUM_THREADS=1
mkdir -p "$out"
warm_time=$warmup
export_warm=()
[[ $from == warm ]] && export_warm=(--export-warm)
block_steps=$((block_chunks * chunk))

calc() { awk "BEGIN{printf \"%.4g\", $1}"; }
stats() {  # median min max of the numbers on stdin
    sort -g | awk '{v[NR] = $1} END{if (!NR) {print "- - -"; exit}
                                   m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
                                   printf "%.4g %.4g %.4g\n", m, v[1], v[NR]}'
}
q_stats() {  # mean and standard error of the numbers on stdin
    awk '{s += $1; ss += $1 * $1; n++} END{m = s / n; v = (ss - n * m * m) / (n - 1); if (v < 0) v = 0
                                           printf "%.4g %.2g\n", m, sqrt(v / n)}'
}

run_lammps() {  # run_lammps LMP P SCENE TAG: rate, overhead seconds and Q of one LAMMPS run
    local lmp=$1 p=$2 s=$3 tag=$4
    local log=$out/$s.$tag.np$p.log rlog=$out/$s.$tag.np$p.rlog
    local cmd=("$lmp" -in "$here/discharge.in" -var data "$out/$s.data" -var scene "$out/$s.scene"
               -var here "$here" -var chunk "$chunk" -var warm_chunks "$warm_chunks" -var blocks "$blocks"
               -var block_chunks "$block_chunks" -var rlog "$rlog" -log "$log" -screen none -nocite)
    if ((p > 1)); then
        ((has_mpirun)) || { echo "discharge.sh: no mpirun (openmpi-bin): LAMMPS on $p ranks skipped" >&2; echo "- - - -"; return; }
        mpirun --allow-run-as-root -np "$p" "${cmd[@]}" > "$log.out" 2>&1 || { echo "discharge.sh: LAMMPS failed (see $log)" >&2; echo "- - - -"; return; }
    else
        "${cmd[@]}" > "$log.out" 2>&1 || { echo "discharge.sh: LAMMPS failed (see $log)" >&2; echo "- - - -"; return; }
    fi
    local n ts
    n=$(jq -r '.cases[0].bodies' "$out/$s.export.json")
    ts=$(awk '/^discharge-bench: timed start step/{print $NF}' "$log")
    # loop seconds of the timed runs; wall seconds of the timed part (reinsert.py's clock)
    local loop wall
    loop=$(awk '/^discharge-bench: timed start/{on=1} on && /^Loop time of/{t += $4} END{printf "%.6g", t}' "$log")
    wall=$(awk -v ts="$ts" '!/^#/ && $1 == ts {a = $5} !/^#/ {b = $5} END{printf "%.6g", b - a}' "$rlog")
    local rate over q
    rate=$(calc "$n * $blocks * $block_steps / $loop")
    over=$(calc "$wall - $loop")
    q=$(awk -v ts="$ts" -v bs="$block_steps" -v nb="$blocks" -v dt=$dt '!/^#/ && $1 > ts {
            b = int(($1 - ts - 1) / bs); if (b < nb) c[b] += $3}
            END{for (b = 0; b < nb; ++b) print c[b] / (bs * dt)}' "$rlog" | q_stats)
    echo "$rate $over $q"
}

run_grainflow() {  # run_grainflow BENCH_STEP TAG P SCENE: rate median, min, max and Q of one bench_step run
    local bin=$1 tag=$2 p=$3 s=$4
    local j=$out/$s.$tag.t$p.json
    "$bin" --case "$s" --cache "$cache" --warmup "$warm_time" --repeats "$blocks" --steps "$block_steps" \
        --threads "$p" --json "$j" > "$out/$s.$tag.t$p.log" 2>&1 || { echo "discharge.sh: bench_step failed (see $out/$s.$tag.t$p.log)" >&2; echo "- - - - -"; return; }
    local rate q
    rate=$(jq -r '.cases[0].body_steps_per_second | "\(.median) \(.min) \(.max)"' "$j")
    q=$(jq -r --argjson t "$(calc "$block_steps * $dt")" '.cases[0].discharged_per_repeat[] / $t' "$j" | q_stats)
    echo "$rate $q"
}

results=$out/results.txt
: > "$results"
IFS=, read -r -a scene_list <<< "$scenes"
for s in "${scene_list[@]}"; do
    case $s in lateral-disc-0 | lateral-mix-0.5 | two-mix-0.5) ;; *) echo "discharge.sh: unknown scene '$s'" >&2; exit 2 ;; esac
    echo "[$s] grainflow's warm-up of $warm_time time units (cached in $cache) and the export (--from $from)" >&2
    "$bench" --case "$s" --cache "$cache" --warmup "$warm_time" --repeats 1 --steps 1 --export-lammps "$out" "${export_warm[@]}" \
        --json "$out/$s.export.json" > "$out/$s.export.log" 2>&1 \
        || { echo "discharge.sh: bench_step failed for $s (see $out/$s.export.log)" >&2; exit 1; }
    for ((r = 1; r <= repeats; ++r)); do
        for p in $procs; do
            l="- - - -"; nl="- - - -"; a="- - - - -"
            [[ -n $lmp_debian ]] && l=$(run_lammps "$lmp_debian" "$p" "$s" debian)
            g=$(run_grainflow "$bench" grainflow "$p" "$s")
            [[ -n $lmp_native ]] && nl=$(run_lammps "$lmp_native" "$p" "$s" native)
            [[ -n $avx2 ]] && a=$(run_grainflow "$avx2" avx2 "$p" "$s")
            echo "$s $p $r | $l | $nl | $g | $a" | tee -a "$results" >&2
        done
    done
done

# the table: medians over rounds of each (scene, P)
{
    echo "discharge.sh: $(date -u +%Y-%m-%dT%H:%MZ), $(lscpu | sed -n 's/^Model name: *//p'), $(nproc --all) cores," \
        "load $(cut -d' ' -f1-3 /proc/loadavg)"
    if [[ $from == warm ]]; then
        echo "  from grainflow's discharge $warm_time time units after the opening (LAMMPS: $warm_chunks x $chunk untimed steps more);"
    else
        echo "  from the settled bed: each code opens it and warms up for $warm_time time units ($warm_chunks x $chunk steps);"
    fi
    echo "  then $blocks blocks of $block_steps steps; LAMMPS reinsertion every $chunk steps"
    echo "  LAMMPS (Debian): ${lmp_debian:-absent}; native: ${lmp_native:-absent}; grainflow: $bench; avx2: ${avx2:-absent}"
    [[ -n $lmp_debian ]] && { grep -h "^discharge-bench: rigid body" "$out"/*.debian.np1.log 2> /dev/null || true; } | sort -u | sed "s/^discharge-bench: /  LAMMPS /"
    printf "\n%-16s %2s %11s %9s %11s %11s %9s %9s %11s %9s  %-18s %-18s %-18s %-18s\n" scene P LAMMPS +overhead native \
        grainflow "g/LAMMPS" "g/native" avx2 "a/LAMMPS" "Q LAMMPS" "Q native" "Q grainflow" "Q avx2"
    for s in "${scene_list[@]}"; do
        for p in $procs; do
            rows=$(awk -v s="$s" -v p="$p" '$1 == s && $2 == p' "$results")
            col() { awk -F'|' -v c="$1" -v f="$2" '{split($c, a, " "); if (a[f] != "" && a[f] != "-") print a[f]}' <<< "$rows" \
                        | stats | cut -d' ' -f1; }
            lr=$(col 2 1); lo=$(col 2 2); lq=$(col 2 3); le=$(col 2 4)
            nr=$(col 3 1); nq=$(col 3 3); ne=$(col 3 4)
            gr=$(col 4 1); gq=$(col 4 4); ge=$(col 4 5)
            ar=$(col 5 1); aq=$(col 5 4); ae=$(col 5 5)
            ratio() { [[ $1 == - || $2 == - ]] && echo - || calc "$1 / $2"; }
            printf "%-16s %2s %11s %9s %11s %11s %9s %9s %11s %9s  %-18s %-18s %-18s %-18s\n" "$s" "$p" "$lr" "${lo}s" "$nr" \
                "$gr" "$(ratio "$gr" "$lr")" "$(ratio "$gr" "$nr")" "$ar" "$(ratio "$ar" "$lr")" "$lq +- $le" "$nq +- $ne" \
                "$gq +- $ge" "$aq +- $ae"
        done
    done
    echo
    echo "body-steps/s (bodies, not circles); LAMMPS from its timed runs' Loop time (setups between the runs of"
    echo "$chunk steps and reinsert.py not included: +overhead seconds for the whole timed part); grainflow (and avx2,"
    echo "the --avx2 build) the median of its $blocks blocks. Q: bodies per time unit, mean of the $blocks blocks +- standard error."
    echo "Per-round rows: $results; logs in $out/"
} | tee "$out/discharge.txt"
