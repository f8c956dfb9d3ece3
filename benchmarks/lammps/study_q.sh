#!/usr/bin/env bash
# study_q.sh: the flow rate of grainflow against LAMMPS at the study's scale
# (issue 30; benchmarks/README.md, "study_q.sh"): the side-wall silo at W = 25,
# X_db = 0 and 0.5, N = 15000 (scenes/study/lateral_W25_xdb0.00.json and
# _xdb0.50.json), several fill seeds, as a queue of independent long runs.
#
#   benchmarks/lammps/study_q.sh manifest OUT [options]   write OUT/MANIFEST and what its lines need
#   benchmarks/lammps/study_q.sh job OUT NAME             one line of the MANIFEST (what it runs)
#   benchmarks/lammps/study_q.sh collect OUT [--block B] [--window W]
#                                                         Q of every finished run: OUT/study_q.{json,md}
#   benchmarks/lammps/study_q.sh check OUT [--grainflow P] [--export P] [--lmp P]
#                                                         the whole chain at a tiny scale (about
#                                                         a minute of CPU), with its assertions
#
# Run the queue, one line at a time, each on one core (a line is one process
# on one thread or MPI rank; stopping parallel with SIGTERM sends SIGINT to the
# running line, and grainflow writes its checkpoint; docs/sweeps.md):
#
#   benchmarks/lammps/study_q.sh manifest OUT --beds /path/to/runs/beds
#   parallel -j 1 --termseq INT,120000,KILL,25 --joblog OUT/joblog.txt < OUT/MANIFEST
#   benchmarks/lammps/study_q.sh collect OUT
#
# The lines, for each composition c (disc: X_db = 0; mix: X_db = 0.5) and fill
# seed s (the scene's particles.seed: the fill's and the reinsertion's streams):
#   bed_c_s      grainflow's settled bed of the seed (`grainflow settle`, into
#                OUT/beds; --beds DIR: a bed already in DIR is copied, never
#                written there) and its export for LAMMPS (lammps_export:
#                OUT/export/c_s_bed.*, and c_s_fill.*, the fill before settling)
#   g_c_s        grainflow from its bed: `grainflow run --continue` of the scene
#                with the discharge WARM + STEADY time units long, no observers
#                (restartable: a stopped line resumes from its checkpoint)
#   l_c_s        LAMMPS from the same bed, exported (discharge.in with
#                reinsert.py: grainflow's reinsertion rule; no contact history
#                in the file), the same time; dumbbells with LAMMPS' inertia
#                (fix rigid/small: 3D spheres, 7 pi/40 = 0.550)
#   l2d_mix_s    the same with the exact 2D inertia (3 pi/16 = 0.589;
#                discharge.in -var rigid2d)
#   lfill_c_s    LAMMPS from its own fill: the same fill (grainflow's placement
#                of seed s, before any step) settled by LAMMPS (settle.in,
#                grainflow's settling rule), then discharged as l_c_s
#   lfill2d_mix_s  (--fill-i2d) the same with the 2D inertia throughout
# No line needs the lines before it to have run: a line makes what it lacks
# first (bed_c_s's work, cheap once done; two lines making the same bed at
# once wait for each other: grainflow's bed lock). A line whose result exists
# (OUT/runs/NAME/result.json; for bed_c_s its exports) is skipped; a stopped
# LAMMPS line starts again from its beginning (the settled bed of lfill_c_s is
# kept). Each line logs to OUT/logs/NAME.log and writes its exit status to
# OUT/logs/NAME.status.
#
# Every run records its discharge events against time (grainflow:
# discharge.csv; LAMMPS: events.csv of reinsert.py, the same columns; LAMMPS
# tests the bodies every --chunk steps, so its event times are those of the
# tests, up to chunk dt late), so that collect (study_q.py) fits Q after the
# transient: each code's mean Q per composition and its uncertainty from the
# spread between the seeds and the runs' long blocks, the codes' difference in
# units of its combined error, the transient in windows from the opening, and
# the beds' packing and dumbbell orientations.
#
# manifest options:
#   --seeds "1 2 3"        fill seeds (default 1 2 3)
#   --compositions "disc mix"
#   --steady T             time units of steady flow after the warm-up (default 40)
#   --warm-disc T          the discs' warm-up, the transient skipped (default 8)
#   --warm-mix T           the mixture's (default 25: its Q rises for about 25
#                          time units from grainflow's fill, issue 30)
#   --chunk K              LAMMPS steps between reinsertion tests (default 200)
#   --fill-i2d             add lfill2d_mix_s (LAMMPS' own fill with the 2D inertia)
#   --no-fill              leave out lfill_* (LAMMPS' own fill)
#   --beds DIR             a bed cache to copy the scenes' beds from when there
#                          (read only; e.g. the study's runs/beds)
#   --set KEY=JSON         a scene key for every scene (repeatable), e.g.
#                          --set particles.N=300 --set geometry.half_width=10
#                          (what `study_q.sh check` does)
#   --grainflow PATH, --export PATH, --lmp PATH   the programs (default: this
#                          checkout's build/release/apps/grainflow and
#                          build/release/benchmarks/lammps_export, lmp on PATH)
# Needs: jq, Debian's lammps and python3-lammps (with numpy) under /usr/bin/python3.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
self=$here/study_q.sh
dt=1e-4  # the scenes' step (checked against the scene in `manifest`)

die() { echo "study_q.sh: $*" >&2; exit 2; }
usage() { awk 'NR > 1 && /^#/{sub(/^# ?/, ""); print; next} NR > 1{exit}' "${BASH_SOURCE[0]}"; }

# ---- manifest ------------------------------------------------------------------------

manifest() {
    local out=$1
    shift
    local seeds="1 2 3" comps="disc mix" steady=40 warm_disc=8 warm_mix=25 chunk=200 fill=1 fill2d=0 beds=""
    local grainflow=$root/build/release/apps/grainflow export=$root/build/release/benchmarks/lammps_export
    local lmp_bin
    lmp_bin=$(command -v lmp || true)
    local sets=()
    while [[ $# -gt 0 ]]; do
        case $1 in
            --seeds) seeds=$2; shift ;;
            --compositions) comps=$2; shift ;;
            --steady) steady=$2; shift ;;
            --warm-disc) warm_disc=$2; shift ;;
            --warm-mix) warm_mix=$2; shift ;;
            --chunk) chunk=$2; shift ;;
            --fill-i2d) fill2d=1 ;;
            --no-fill) fill=0 ;;
            --beds) beds=$2; shift ;;
            --set) sets+=("$2"); shift ;;
            --grainflow) grainflow=$(realpath -m "$2"); shift ;;
            --export) export=$(realpath -m "$2"); shift ;;
            --lmp) lmp_bin=$(realpath -m "$2"); shift ;;
            *) die "manifest: unknown option '$1' (study_q.sh --help)" ;;
        esac
        shift
    done
    [[ -x $grainflow ]] || die "no grainflow at $grainflow (cmake --build build/release --target grainflow_app)"
    [[ -x $export ]] || die "no lammps_export at $export (cmake --build build/release --target lammps_export)"
    [[ -n $lmp_bin && -x $lmp_bin ]] || die "no lmp (Debian's lammps package; --lmp PATH)"
    /usr/bin/python3 -c 'import lammps, numpy' 2> /dev/null || die "reinsert.py needs Debian's python3-lammps and python3-numpy"
    command -v jq > /dev/null || die "needs jq"
    [[ $chunk =~ ^[1-9][0-9]*$ ]] || die "--chunk must be a positive integer, got '$chunk'"
    for c in $comps; do [[ $c == disc || $c == mix ]] || die "--compositions: disc or mix, got '$c'"; done
    for s in $seeds; do [[ $s =~ ^[1-9][0-9]*$ ]] || die "--seeds: positive integers, got '$s'"; done
    for v in steady warm_disc warm_mix; do
        # whole chunks of LAMMPS steps (and whole steps)
        awk -v t="${!v}" -v k="$chunk" -v dt=$dt 'BEGIN{n = t / (k * dt); exit !(t > 0 && n == int(n + 0.5) && n - int(n + 0.5) < 1e-9 && int(n + 0.5) - n < 1e-9)}' \
            || die "--${v//_/-} must be > 0 and a whole number of chunks of $chunk steps of $dt, got '${!v}'"
    done
    mkdir -p "$out"/{scenes,beds,export,runs,logs}
    out=$(cd "$out" && pwd)
    # a folder of another plan's runs would mix their results: refused (more
    # seeds or compositions with the same settings are fine)
    if [[ -f $out/plan.json ]]; then
        local was now
        was=$(jq -c '[.steady, .warm, .chunk, .sets]' "$out/plan.json")
        now=$(jq -nc --argjson a "$steady" --argjson b "$warm_disc" --argjson c "$warm_mix" --argjson d "$chunk" \
            --arg e "${sets[*]}" '[$a, {disc: $b, mix: $c}, $d, $e]')
        [[ $was == "$now" ]] || die "manifest: $out holds the runs of other settings ($was, now $now): choose another OUT"
    fi
    # the scenes: the study's, with the seed, the discharge's length, no observers
    local names=() c s x warm
    for c in $comps; do
        if [[ $c == disc ]]; then x=0.00; warm=$warm_disc; else x=0.50; warm=$warm_mix; fi
        for s in $seeds; do
            /usr/bin/python3 - "$root/scenes/study/lateral_W25_xdb$x.json" "$out/scenes/${c}_s$s.json" "$s" \
                "$warm" "$steady" "$out/beds" "${sets[@]}" <<'PY'
import json, sys
src, dst, seed, warm, steady, beds = sys.argv[1:7]
s = json.load(open(src))
s["$comment"] = "benchmarks/lammps/study_q.sh: %s with seed %s, discharge %s + %s" % (src.split("/")[-1], seed, warm, steady)
s["particles"]["seed"] = int(seed)
s["phases"]["discharge"] = {"time": float(warm) + float(steady), "fit_from": float(warm)}
s["phases"]["settle"]["cache"] = beds
s["observers"] = {}
s["outputs"] = {"timeseries_every": 0.1, "dump_every": 0, "checkpoint_every": 5}
s["threads"] = 1
for kv in sys.argv[7:]:
    key, _, value = kv.partition("=")
    node = s
    *path, leaf = key.split(".")
    for k in path:
        node = node.setdefault(k, {})
    node[leaf] = json.loads(value)
json.dump(s, open(dst, "w"), indent=1)
PY
            # the scene must be valid (exit 2 otherwise) and of dt
            "$grainflow" validate "$out/scenes/${c}_s$s.json" > "$out/scenes/${c}_s$s.validated.json" 2> "$out/logs/validate_${c}_s$s.log" \
                || die "the scene $out/scenes/${c}_s$s.json is not valid: $(tail -1 "$out/logs/validate_${c}_s$s.log")"
            [[ $(jq -r .dt "$out/scenes/${c}_s$s.validated.json") == 0.0001 ]] || die "the scenes' dt must be $dt"
            # a bed already in --beds: copied (read only there)
            local bed
            bed=$("$export" "$out/scenes/${c}_s$s.json" --bed-path)
            echo "$bed" > "$out/scenes/${c}_s$s.bed"
            if [[ -n $beds ]]; then
                local src=$beds/$(basename "$bed")
                if [[ -f $src && -f ${src%.ckpt}.json && ! -f ${bed%.ckpt}.json ]]; then
                    cp "$src" "$bed.copy" && mv "$bed.copy" "$bed"
                    if [[ -f ${src%.ckpt}.sum ]]; then cp "${src%.ckpt}.sum" "${bed%.ckpt}.sum"; fi
                    cp "${src%.ckpt}.json" "${bed%.ckpt}.json.copy" && mv "${bed%.ckpt}.json.copy" "${bed%.ckpt}.json"
                    echo "study_q.sh: copied the bed $src" >&2
                fi
            fi
            names+=("bed_${c}_s$s" "g_${c}_s$s" "l_${c}_s$s")
            if [[ $c == mix ]]; then names+=("l2d_${c}_s$s"); fi
            if ((fill)); then names+=("lfill_${c}_s$s"); fi
            if [[ $c == mix ]] && ((fill2d)); then names+=("lfill2d_${c}_s$s"); fi
        done
    done
    # the plan: what the jobs read
    jq -n --arg root "$root" --arg grainflow "$grainflow" --arg export "$export" --arg lmp "$lmp_bin" \
        --argjson steady "$steady" --argjson warm_disc "$warm_disc" --argjson warm_mix "$warm_mix" \
        --argjson chunk "$chunk" --argjson dt "$dt" --arg sets "${sets[*]}" \
        --argjson bodies "$(jq -r .particles.N "$out/scenes/$(echo "${names[0]}" | sed 's/^bed_//').validated.json")" \
        --argjson names "$(printf '%s\n' "${names[@]}" | jq -R . | jq -s .)" \
        '{root: $root, grainflow: $grainflow, export: $export, lmp: $lmp, steady: $steady,
          warm: {disc: $warm_disc, mix: $warm_mix}, chunk: $chunk, dt: $dt, sets: $sets, bodies: $bodies,
          lines: $names, runs: [$names[] | select(startswith("bed_") | not)]}' > "$out/plan.json"
    : > "$out/MANIFEST.next"
    local n
    for n in "${names[@]}"; do printf '%q job %q %q\n' "$self" "$out" "$n" >> "$out/MANIFEST.next"; done
    mv "$out/MANIFEST.next" "$out/MANIFEST"
    estimate "$out" > "$out/ESTIMATE"
    echo "study_q.sh: ${#names[@]} lines in $out/MANIFEST; estimated CPU time in $out/ESTIMATE:" >&2
    tail -1 "$out/ESTIMATE" >&2
}

# The CPU seconds of each line, from measured speeds (benchmarks/README.md,
# "study_q.sh"): body-steps per CPU second of one thread or rank on the
# project's 2-core VM (grainflow's discharges at N = 15000: 4.5e7 discs, 1.7e7
# mixture; LAMMPS' discharge.in, the reinsertion's calls included, measured as
# the CPU time of 1000 steps more: 8.1e6 discs, 3.7e6 mixture, 3.3e6 with the
# 2D inertia's file rewritten every chunk), and the settling's steps from
# grainflow's seed-1 beds (settled at t = 55 and 52, about 4 time units of it
# at dt, the rest at fill_dt) at the discharge's speed (the fall starts
# dilute: an upper bound); a bed already in OUT/beds (copied from --beds):
# its export only. Scaled by N, so not meaningful for a tiny --set.
estimate() {
    local out=$1 n cached="{}"
    for n in $(jq -r '.lines[] | select(startswith("bed_")) | ltrimstr("bed_")' "$out/plan.json"); do
        local bed
        bed=$(cat "$out/scenes/$n.bed")
        if [[ -f ${bed%.ckpt}.json ]]; then cached=$(jq -c --arg n "$n" '. + {($n): true}' <<< "$cached"); fi
    done
    jq -r --slurpfile p "$out/plan.json" --argjson cached "$cached" -n '
      $p[0] as $p | ($p.steady) as $st |
      ($p.bodies) as $n | def n: $n;
      def steps(t): t / $p.dt;
      def settle(c): (if c == "disc" then 55 else 52 end) as $t | (($t - 4) / 2e-4 + 4 / $p.dt);
      def rate(code; c): {"g": {"disc": 4.5e7, "mix": 1.7e7}, "l": {"disc": 8.1e6, "mix": 3.7e6},
                          "l2d": {"mix": 3.3e6}}[code][c];
      ($p.lines[] | capture("^(?<k>[a-z0-9]+)_(?<c>disc|mix)_s(?<s>[0-9]+)$")) as $m |
      ($m.c) as $c | ($p.warm[$c] + $st) as $T |
      (if $m.k == "bed" then (if $cached["\($c)_s\($m.s)"] then 2 else settle($c) * n / rate("g"; $c) end)
       elif $m.k == "g" then steps($T) * n / rate("g"; $c)
       elif $m.k == "l" then steps($T) * n / rate("l"; $c)
       elif $m.k == "l2d" then steps($T) * n / rate("l2d"; $c)
       elif $m.k == "lfill" then (settle($c) + steps($T)) * n / rate("l"; $c)
       else (settle($c) + steps($T)) * n / rate("l2d"; $c) end) as $sec |
      "\($m.k)_\($c)_s\($m.s) \($sec | floor) s (\($sec / 3600 * 100 | floor / 100) h)"' > "$out/ESTIMATE.lines"
    cat "$out/ESTIMATE.lines"
    awk '{s += $2} END{printf "total %d s (%.1f h of CPU on one core)\n", s, s / 3600}' "$out/ESTIMATE.lines"
    rm -f "$out/ESTIMATE.lines"
}

# ---- jobs ----------------------------------------------------------------------------

plan() { jq -r "$1" "$out/plan.json"; }

# grainflow's bed of the scene (settled into OUT/beds unless there) and its exports
ensure_bed() {
    local c=$1 s=$2 scene=$out/scenes/${1}_s$2.json
    local bed_json=$out/export/${c}_s${s}_bed.json fill_json=$out/export/${c}_s${s}_fill.json
    if [[ ! -f $bed_json ]]; then
        echo "study_q.sh: $(date -u +%FT%TZ) the bed of $scene (grainflow settle; skipped if in its cache)"
        "$(plan .grainflow)" settle "$scene" --threads 1
        "$(plan .export)" "$scene" --out "$out/export/${c}_s${s}_bed"  # (.json last: the export is whole)
    fi
    if [[ ! -f $fill_json ]]; then
        "$(plan .export)" "$scene" --out "$out/export/${c}_s${s}_fill" --fill
    fi
}

# timed PREFIX CMD...: CMD's CPU seconds (user + system) appended to PREFIX.cpu;
# CMD's exit status (GNU time ignores SIGINT while it waits: the signal that
# stops a line reaches CMD, grainflow writes its checkpoint)
timed() {
    local f=$1
    shift
    local rc=0
    /usr/bin/time -f "%U %S" -o "$f.time" "$@" || rc=$?
    awk 'NF == 2 && $1 ~ /^[0-9.]+$/ {printf "%.3f\n", $1 + $2}' "$f.time" >> "$f.cpu" 2> /dev/null || true
    rm -f "$f.time"
    return $rc
}
cpu_sum() { awk '{s += $1} END{printf "%.3f", s}' "$1.cpu" 2> /dev/null || echo 0; }

write_result() {  # write_result DIR JSON: the line's result, whole or not at all (not when JSON is not an object)
    jq -e 'type == "object"' <<< "$2" > /dev/null 2>&1 || { echo "study_q.sh: no result for $1 (the result's JSON failed)" >&2; return 1; }
    printf '%s\n' "$2" > "$1/result.json.next"
    mv "$1/result.json.next" "$1/result.json"
}

job_grainflow() {
    local c=$1 s=$2 dir=$out/runs/g_${1}_s$2
    ensure_bed "$c" "$s"
    mkdir -p "$dir"
    local rc=0
    timed "$dir/grainflow" "$(plan .grainflow)" run "$out/scenes/${c}_s$s.json" --out "$dir/run" --continue --threads 1 || rc=$?
    if ((rc != 0)); then return $rc; fi
    jq -e '.complete == true' "$dir/run/summary.json" > /dev/null || { echo "study_q.sh: $dir/run is not complete" >&2; return 1; }
    write_result "$dir" "$(jq -n --slurpfile sm "$dir/run/summary.json" --slurpfile b "$out/export/${c}_s${s}_bed.json" \
        --arg c "$c" --argjson s "$s" --argjson warm "$(plan ".warm.$c")" --argjson cpu "$(cpu_sum "$dir/grainflow")" \
        --argjson dt $dt \
        '{code: "grainflow", variant: "bed", composition: $c, seed: $s, warm: $warm, end_time: $sm[0].time,
          events: "run/discharge.csv", bed_data: ($b[0].files.data), bed_file: $b[0].bed, half_width: $b[0].half_width,
          bodies: $sm[0].simulation.bodies, cpu_seconds: $cpu,
          body_steps_per_cpu_second: ($sm[0].simulation.bodies * $sm[0].time / $dt / $cpu),
          discharge_body_steps_per_second: $sm[0].performance.body_steps_per_second,
          Q_grainflow_fit: $sm[0].flow_rate.total}')"
}

# lammps_discharge DIR DATA SCENE I2D C SEED: discharge.in from DATA with the walls
# and band of SCENE, WARM + STEADY time units, in DIR/work; its files moved into
# DIR at the end (a stopped run leaves DIR/work, removed when the line runs again)
lammps_discharge() {
    local dir=$1 data=$2 scene=$3 i2d=$4 c=$5 seed=$6
    local chunk warm steady warm_chunks steady_chunks
    chunk=$(plan .chunk)
    warm=$(plan ".warm.$c")
    steady=$(plan .steady)
    warm_chunks=$(awk -v t="$warm" -v k="$chunk" -v dt=$dt 'BEGIN{printf "%d", t / (k * dt) + 0.5}')
    steady_chunks=$(awk -v t="$steady" -v k="$chunk" -v dt=$dt 'BEGIN{printf "%d", t / (k * dt) + 0.5}')
    rm -rf "$dir/work" "$dir/lammps.cpu"
    mkdir -p "$dir/work"
    local w=$dir/work extra=() rc=0
    if [[ -n $i2d ]]; then extra=(-var rigid2d "$w/rigid2d.infile"); fi
    echo "study_q.sh: $(date -u +%FT%TZ) LAMMPS discharges $data ($warm + $steady time units, chunks of $chunk steps)"
    OMP_NUM_THREADS=1 timed "$dir/lammps" "$(plan .lmp)" -in "$here/discharge.in" -var data "$data" -var scene "$scene" \
        -var here "$here" -var chunk "$chunk" -var warm_chunks "$warm_chunks" -var blocks 1 \
        -var block_chunks "$steady_chunks" -var seed "$seed" -var rlog "$w/reinsert.log" -var events "$w/events.csv" \
        "${extra[@]}" -log "$w/lammps.log" -screen none -nocite || rc=$?
    if ((rc != 0)); then echo "study_q.sh: LAMMPS stopped or failed ($rc; $w/lammps.log)" >&2; return $rc; fi
    grep -q "^discharge-bench: done" "$w/lammps.log" || { echo "study_q.sh: LAMMPS did not finish ($w/lammps.log)" >&2; return 1; }
    mv "$w/events.csv" "$w/reinsert.log" "$w/lammps.log" "$dir/"
    rm -rf "$w"
}

lammps_result() {  # lammps_result DIR VARIANT C S BED_DATA
    local dir=$1 variant=$2 c=$3 s=$4 bed=$5
    local end inertia
    end=$(awk '!/^#/ {t = $2} END{print t}' "$dir/reinsert.log")
    inertia=$(sed -n 's/^discharge-bench: rigid body mass \([^ ]*\) inertia x y z \(.*\)$/\1 \2/p' "$dir/lammps.log" | head -1)
    write_result "$dir" "$(jq -n --arg v "$variant" --arg c "$c" --argjson s "$s" --argjson warm "$(plan ".warm.$c")" \
        --argjson tend "$end" --arg bed "$bed" --argjson hw "$(jq -r .half_width "$out/export/${c}_s${s}_bed.json")" \
        --argjson n "$(jq -r .bodies "$out/export/${c}_s${s}_bed.json")" --argjson cpu "$(cpu_sum "$dir/lammps")" \
        --argjson scpu "$(cpu_sum "$dir/settle")" --arg inertia "$inertia" --argjson chunk "$(plan .chunk)" --argjson dt $dt \
        '{code: "lammps", variant: $v, composition: $c, seed: $s, warm: $warm, end_time: $tend, events: "events.csv",
          bed_data: $bed, half_width: $hw, bodies: $n, chunk: $chunk, cpu_seconds: $cpu, settle_cpu_seconds: $scpu,
          body_steps_per_cpu_second: ($n * $tend / $dt / $cpu),
          rigid_body_mass_and_principal_inertia: (if $inertia == "" then null else ($inertia | split(" ") | map(tonumber)) end)}')"
}

job_lammps() {  # job_lammps VARIANT C S NAME: from grainflow's exported bed
    local variant=$1 c=$2 s=$3 dir=$out/runs/$4 i2d=
    ensure_bed "$c" "$s"
    mkdir -p "$dir"
    if [[ $variant == bed-i2d ]]; then i2d=1; fi
    lammps_discharge "$dir" "$out/export/${c}_s${s}_bed.data" "$out/export/${c}_s${s}_bed.scene" "$i2d" "$c" "$s"
    lammps_result "$dir" "$variant" "$c" "$s" "$out/export/${c}_s${s}_bed.data"
}

job_lammps_fill() {  # job_lammps_fill VARIANT C S NAME: LAMMPS settles the fill, then discharges it
    local variant=$1 c=$2 s=$3 dir=$out/runs/$4 i2d=
    ensure_bed "$c" "$s"
    mkdir -p "$dir"
    if [[ $variant == fill-i2d ]]; then i2d=1; fi
    local fill=$out/export/${c}_s${s}_fill
    if [[ ! -f $dir/settled.data ]]; then
        rm -rf "$dir/settle" "$dir/settle.cpu"
        mkdir -p "$dir/settle"
        local extra=() rc=0
        if [[ -n $i2d ]]; then extra=(-var rigid2d "$dir/settle/rigid2d.infile"); fi
        echo "study_q.sh: $(date -u +%FT%TZ) LAMMPS settles the fill $fill.data"
        OMP_NUM_THREADS=1 timed "$dir/settle" "$(plan .lmp)" -in "$here/settle.in" -var data "$fill.data" \
            -var out "$dir/settle/settled.data" -var here "$here" -var hw "$(jq -r .half_width "$fill.json")" \
            -var fill_dt "$(jq -r .fill_dt "$fill.json")" -var dt "$(jq -r .dt "$fill.json")" \
            -var threshold "$(jq -r .settle_threshold "$fill.json")" -var max_time "$(jq -r .settle_max_time "$fill.json")" \
            "${extra[@]}" -log "$dir/settle/lammps.log" -screen none -nocite || rc=$?
        if ((rc != 0)); then echo "study_q.sh: LAMMPS' settling stopped or failed ($rc; $dir/settle/lammps.log)" >&2; return $rc; fi
        grep -q "^settle: wrote" "$dir/settle/lammps.log" || { echo "study_q.sh: LAMMPS' settling did not finish" >&2; return 1; }
        grep "^settle: " "$dir/settle/lammps.log"
        mv "$dir/settle/lammps.log" "$dir/settle.log"
        mv "$dir/settle/settled.data" "$dir/settled.data"  # last: the settled bed is whole
        rm -rf "$dir/settle"
    fi
    lammps_discharge "$dir" "$dir/settled.data" "$fill.scene" "$i2d" "$c" "$s"
    lammps_result "$dir" "$variant" "$c" "$s" "$dir/settled.data"
}

# whether line NAME's result is there
line_done() {
    local name=$1
    if [[ $name == bed_* ]]; then
        [[ -f $out/export/${name#bed_}_bed.json && -f $out/export/${name#bed_}_fill.json ]]
    else
        [[ -f $out/runs/$name/result.json ]]
    fi
}

# one line: skipped when done, else its work (in a process of its own, under
# set -e) logged to OUT/logs/NAME.log; its exit status in OUT/logs/NAME.status
job() {
    out=$(cd "$1" && pwd)
    local name=$2 rc=0
    [[ -f $out/plan.json ]] || die "job: no $out/plan.json (study_q.sh manifest $out first)"
    jq -e --arg n "$name" '.lines | index($n)' "$out/plan.json" > /dev/null || die "job: '$name' is not a line of $out/MANIFEST"
    local log=$out/logs/$name.log
    echo "study_q.sh: $(date -u +%FT%TZ) job $name on $(hostname), load $(cut -d' ' -f1-3 /proc/loadavg)" >> "$log"
    if line_done "$name"; then
        echo "study_q.sh: $name done before: skipped" >> "$log"
    else
        "$self" _run "$out" "$name" >> "$log" 2>&1 || rc=$?
        echo "study_q.sh: $(date -u +%FT%TZ) job $name: exit status $rc" >> "$log"
    fi
    echo "$rc" > "$out/logs/$name.status"
    return $rc
}

run_line() {
    out=$1
    local name=$2
    local k=${name%%_*} rest=${name#*_}
    local c=${rest%_s*} s=${rest##*_s}
    case $k in
        bed) ensure_bed "$c" "$s" ;;
        g) job_grainflow "$c" "$s" ;;
        l) job_lammps bed "$c" "$s" "$name" ;;
        l2d) job_lammps bed-i2d "$c" "$s" "$name" ;;
        lfill) job_lammps_fill fill "$c" "$s" "$name" ;;
        lfill2d) job_lammps_fill fill-i2d "$c" "$s" "$name" ;;
        *) die "job: unknown line '$name'" ;;
    esac
}

# ---- check: the chain at a tiny scale -----------------------------------------------------

# Every kind of line on N = 300 bodies in a silo 20 wide (W = 6 from y = 1), two
# seeds, 1 + 4 time units, then collect; asserts that every line succeeded and
# left its result, that a line done is skipped, that the LAMMPS events have
# grainflow's columns, the rigid bodies' inertia of each variant, and that
# collect gives every group its two runs, a finite Q and error, each bed.
check() {
    local dir=$1
    shift
    if [[ -e $dir && ! -f $dir/.study_q_check ]]; then die "check: $dir exists and is not a folder of study_q.sh check"; fi
    rm -rf "$dir"
    mkdir -p "$dir"
    touch "$dir/.study_q_check"
    manifest "$dir" --seeds "1 2" --steady 4 --warm-disc 1 --warm-mix 1 --fill-i2d --set particles.N=300 \
        --set geometry.half_width=10 --set geometry.W=6 --set geometry.bottom=1 "$@"
    out=$(cd "$dir" && pwd)
    local line
    while IFS= read -r line; do bash -c "$line" || true; done < "$out/MANIFEST"
    local fails=0
    ok() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fails=$((fails + 1)); fi; }
    local n
    for n in $(jq -r '.lines[]' "$out/plan.json"); do
        ok "$n: exit status 0" "[[ \$(cat '$out/logs/$n.status' 2> /dev/null) == 0 ]]"
        if [[ $n != bed_* ]]; then ok "$n: result.json" "[[ -f '$out/runs/$n/result.json' ]]"; fi
    done
    "$self" job "$out" g_disc_s1 || true
    "$self" job "$out" l_mix_s1 || true
    ok "a line done is skipped" "tail -1 '$out/logs/l_mix_s1.log' | grep -q skipped"
    ok "LAMMPS' events have grainflow's columns" \
        "[[ \$(head -1 '$out/runs/l_mix_s1/events.csv') == \$(head -1 '$out/runs/g_mix_s1/run/discharge.csv') ]]"
    ok "LAMMPS' dumbbell: the 3D spheres' inertia 7 pi/40" \
        "jq -e '.rigid_body_mass_and_principal_inertia | .[0] > 1.5707963 and .[0] < 1.5707964 and (.[1:] | any(. > 0.54977 and . < 0.54979) and all(. < 0.56))' '$out/runs/l_mix_s1/result.json' > /dev/null"
    ok "with rigid2d: the exact 2D inertia 3 pi/16" \
        "jq -e '.rigid_body_mass_and_principal_inertia | any(.[]; . > 0.58904 and . < 0.58906)' '$out/runs/l2d_mix_s1/result.json' > /dev/null"
    ok "LAMMPS' own fill, 2D inertia: 3 pi/16" \
        "jq -e '.rigid_body_mass_and_principal_inertia | any(.[]; . > 0.58904 and . < 0.58906)' '$out/runs/lfill2d_mix_s1/result.json' > /dev/null"
    "$self" collect "$out" --block 1 --window 1 > "$out/collect.txt" 2>&1 || true
    ok "collect wrote study_q.json and study_q.md" "[[ -s '$out/study_q.json' && -s '$out/study_q.md' ]]"
    ok "collect: every group of two runs, Q >= 0 and finite errors" \
        "jq -e '[.groups[] | select(.n == 2 and .Q >= 0 and (.error | type) == \"number\")] | length == 8' '$out/study_q.json' > /dev/null"
    ok "collect: discharges in every group" \
        "jq -e '[.groups[] | .Q_runs | add] | all(. > 0)' '$out/study_q.json' > /dev/null"
    ok "collect: the comparisons, paired on the same beds" \
        "jq -e '[.comparisons[] | select(.paired != null)] | length == 9' '$out/study_q.json' > /dev/null"
    ok "collect: every run's bed" \
        "jq -e '[.runs[] | select(.bed.height > 20 and .bed.area_fraction > 0.7)] | length == 16' '$out/study_q.json' > /dev/null"
    ok "collect: nothing missing" "jq -e '.missing == []' '$out/study_q.json' > /dev/null"
    if ((fails)); then echo "study_q.sh check: $fails checks failed (logs in $out/logs)"; return 1; fi
    echo "study_q.sh check: all checks passed ($out)"
}

# ---- main ----------------------------------------------------------------------------

[[ $# -ge 1 ]] || { usage; exit 2; }
cmd=$1
shift
case $cmd in
    -h | --help) usage ;;
    manifest) [[ $# -ge 1 ]] || die "manifest OUT [options]"; manifest "$@" ;;
    job) [[ $# -eq 2 ]] || die "job OUT NAME"; job "$@" ;;
    _run) run_line "$@" ;;  # (job's own call: one line's work)
    check) [[ $# -ge 1 ]] || die "check OUT"; check "$@" ;;
    collect) [[ $# -ge 1 ]] || die "collect OUT [--block B] [--window W]"; exec python3 "$here/study_q.py" "$@" ;;
    *) die "unknown command '$cmd' (manifest, job, collect, check; --help)" ;;
esac
