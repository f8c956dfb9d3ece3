#!/usr/bin/env bash
# discharge.sh: grainflow against LAMMPS on the study's discharges (benchmarks/README.md).
#
#   benchmarks/lammps/discharge.sh [BENCH_STEP] [--scenes LIST] [--procs "1 2"]
#       [--chunk K] [--warm-chunks W] [--blocks B] [--block-chunks C] [--repeats R]
#       [--native DIR] [--cache DIR] [--out DIR]
#
# Scenes (--scenes, comma-separated; default all three):
#   lateral-disc-0   lateral discharge, N = 15000, W = 25, X_db = 0 (shape::Disc)
#   lateral-mix-0.5  the same at X_db = 0.5 (shape::Mixture; dumbbells: fix rigid/small)
#   two-mix-0.5      two base orifices W = 20, L = 10, N = 33750, X_db = 0.5
# Both codes start from the same settled bed (bench_step's cached checkpoint,
# exported by `bench_step --export-lammps` as DIR/<scene>.data and its open
# walls as DIR/<scene>.scene), open the orifice at t = 0 and run a warm-up of
# W x K steps (default 10 x 200 = 0.2 time units), then B blocks (default 5) of
# C x K steps (default 2 x 200 = 0.04 time units each): the timed part.
# LAMMPS: discharge.in, reinsertion by reinsert.py between runs of K steps.
# grainflow: bench_step --case <scene> --warmup (W K dt) --repeats B --steps (C K).
# Each of R rounds (default 1) runs, for each process count P of --procs
# (default "1 2"): Debian's LAMMPS on P MPI ranks (mpirun -np P; P = 1 without
# mpirun), grainflow on P threads (--threads P), and the LAMMPS of
# build_native.sh on P ranks when DIR/bin/lmp exists (--native, default
# /work/lammps-native). It prints body-steps/s of each (LAMMPS: bodies x timed
# steps / the sum of the timed runs' "Loop time"; the setups between runs and the
# Python reinsertion calls are not in it and are printed apart as "+overhead"),
# the ratios grainflow / LAMMPS, and both flow rates Q (bodies per time unit,
# mean of the B blocks +- their standard error).
# The defaults finish in a few minutes on an idle 2-core machine; for figures,
# e.g. --warm-chunks 50 --blocks 5 --block-chunks 25 (warm-up 1, 5 x 0.5 time units).
# Without `lmp` on PATH it says so and skips LAMMPS. It is a benchmark, not CI.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
bench=$root/build/release/benchmarks/bench_step
scenes=lateral-disc-0,lateral-mix-0.5,two-mix-0.5
procs="1 2"
chunk=200
warm_chunks=10
blocks=5
block_chunks=2
repeats=1
native=/work/lammps-native
cache=build/bench-cache
out=runs/lammps-discharge
while [[ $# -gt 0 ]]; do
    case $1 in
        --scenes) scenes=$2; shift ;;
        --procs) procs=$2; shift ;;
        --chunk) chunk=$2; shift ;;
        --warm-chunks) warm_chunks=$2; shift ;;
        --blocks) blocks=$2; shift ;;
        --block-chunks) block_chunks=$2; shift ;;
        --repeats) repeats=$2; shift ;;
        --native) native=$2; shift ;;
        --cache) cache=$2; shift ;;
        --out) out=$2; shift ;;
        -h | --help) awk 'NR > 1 && /^#/{sub(/^# ?/, ""); print; next} NR > 1{exit}' "${BASH_SOURCE[0]}"; exit 0 ;;
        -*) echo "discharge.sh: unknown option $1" >&2; exit 2 ;;
        *) bench=$(realpath -m "$1") ;;
    esac
    shift
done
for v in chunk warm_chunks blocks block_chunks repeats; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || { echo "discharge.sh: --${v//_/-} must be a positive integer, got '${!v}'" >&2; exit 2; }
done
((blocks >= 2)) || { echo "discharge.sh: --blocks must be >= 2 (the flow rate's block error), got $blocks" >&2; exit 2; }
cd "$root"
[[ -x $bench ]] || { echo "discharge.sh: no bench_step at $bench (build it first)" >&2; exit 1; }
command -v jq > /dev/null || { echo "discharge.sh: needs jq" >&2; exit 1; }
lmp_debian=$(command -v lmp || true)
[[ -n $lmp_debian ]] || echo "discharge.sh: no lmp on PATH (Debian's lammps package): LAMMPS runs skipped" >&2
lmp_native=
if [[ -x $native/bin/lmp ]]; then lmp_native=$native/bin/lmp
else echo "discharge.sh: no native LAMMPS at $native/bin/lmp (build_native.sh): that column skipped" >&2; fi
has_mpirun=1
command -v mpirun > /dev/null || has_mpirun=0
export OMP_NUM_THREADS=1
mkdir -p "$out"
dt=1e-4
warm_time=$(awk -v w="$warm_chunks" -v k="$chunk" -v dt=$dt 'BEGIN{printf "%.10g", w * k * dt}')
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

run_grainflow() {  # run_grainflow P SCENE: rate median, min, max and Q of one bench_step run
    local p=$1 s=$2 j=$out/$s.grainflow.t$p.json
    "$bench" --case "$s" --cache "$cache" --warmup "$warm_time" --repeats "$blocks" --steps "$block_steps" \
        --threads "$p" --json "$j" > "$out/$s.grainflow.t$p.log" 2>&1 || { echo "discharge.sh: bench_step failed (see $out/$s.grainflow.t$p.log)" >&2; echo "- - - - -"; return; }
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
    echo "[$s] export and grainflow's warm-up of $warm_time time units (cached in $cache)" >&2
    "$bench" --case "$s" --cache "$cache" --warmup "$warm_time" --repeats 1 --steps 1 --export-lammps "$out" \
        --json "$out/$s.export.json" > "$out/$s.export.log" 2>&1 \
        || { echo "discharge.sh: bench_step failed for $s (see $out/$s.export.log)" >&2; exit 1; }
    for ((r = 1; r <= repeats; ++r)); do
        for p in $procs; do
            l="- - - -"; nl="- - - -"
            [[ -n $lmp_debian ]] && l=$(run_lammps "$lmp_debian" "$p" "$s" debian)
            g=$(run_grainflow "$p" "$s")
            [[ -n $lmp_native ]] && nl=$(run_lammps "$lmp_native" "$p" "$s" native)
            echo "$s $p $r | $l | $nl | $g" | tee -a "$results" >&2
        done
    done
done

# the table: medians over rounds of each (scene, P)
{
    echo "discharge.sh: $(date -u +%Y-%m-%dT%H:%MZ), $(lscpu | sed -n 's/^Model name: *//p'), $(nproc --all) cores," \
        "load $(cut -d' ' -f1-3 /proc/loadavg)"
    echo "  warm-up $warm_time time units, then $blocks blocks of $block_steps steps; LAMMPS reinsertion every $chunk steps"
    echo "  LAMMPS (Debian): ${lmp_debian:-absent}; native: ${lmp_native:-absent}; grainflow: $bench"
    [[ -n $lmp_debian ]] && { grep -h "^discharge-bench: rigid body" "$out"/*.debian.np1.log 2> /dev/null || true; } | sort -u | sed "s/^discharge-bench: /  LAMMPS /"
    printf "\n%-16s %2s %11s %9s %11s %11s %9s %9s  %-18s %-18s %-18s\n" scene P LAMMPS +overhead native grainflow \
        "g/LAMMPS" "g/native" "Q LAMMPS" "Q native" "Q grainflow"
    for s in "${scene_list[@]}"; do
        for p in $procs; do
            rows=$(awk -v s="$s" -v p="$p" '$1 == s && $2 == p' "$results")
            col() { awk -F'|' -v c="$1" -v f="$2" '{split($c, a, " "); if (a[f] != "" && a[f] != "-") print a[f]}' <<< "$rows" \
                        | stats | cut -d' ' -f1; }
            lr=$(col 2 1); lo=$(col 2 2); lq=$(col 2 3); le=$(col 2 4)
            nr=$(col 3 1); nq=$(col 3 3); ne=$(col 3 4)
            gr=$(col 4 1); gq=$(col 4 4); ge=$(col 4 5)
            ratio() { [[ $1 == - || $2 == - ]] && echo - || calc "$1 / $2"; }
            printf "%-16s %2s %11s %9s %11s %11s %9s %9s  %-18s %-18s %-18s\n" "$s" "$p" "$lr" "${lo}s" "$nr" "$gr" \
                "$(ratio "$gr" "$lr")" "$(ratio "$gr" "$nr")" "$lq +- $le" "$nq +- $ne" "$gq +- $ge"
        done
    done
    echo
    echo "body-steps/s (bodies, not circles); LAMMPS from its timed runs' Loop time (setups between the runs of"
    echo "$chunk steps and reinsert.py not included: +overhead seconds for the whole timed part); grainflow the"
    echo "median of its $blocks blocks. Q: bodies per time unit, mean of the $blocks blocks +- standard error."
    echo "Per-round rows: $results; logs in $out/"
} | tee "$out/discharge.txt"
