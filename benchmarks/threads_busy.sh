#!/usr/bin/env bash
# threads_busy.sh: the step on 1 and 2 threads, each alone and beside a busy
# process pinned to one core (docs/performance.md, "Threads on a shared
# machine"; benchmarks/README.md).
#
#   benchmarks/threads_busy.sh [--bench PATH] [--case ID] [--steps S] [--repeats R]
#       [--rounds K] [--busy-cpu C|any] [--out DIR] [-- BENCH_STEP_OPTIONS...]
#
# Each of K rounds (default 2) runs bench_step (--bench, default
# build/release/benchmarks/bench_step) on case ID (default bed-disc-0, the
# settled 15000-disc bed) with R repeats of S steps (default 7 x 2000) in
# five settings, in turn:
#   1-alone        --threads 1, nothing else running
#   2-alone        --threads 2
#   1-busy         --threads 1 beside a busy loop pinned to cpu C (taskset -c C,
#                  default 1; `any`: not pinned, the scheduler moves it)
#   2-busy         --threads 2 beside it: the step may fall back to one thread
#   2-busy-nofb    --threads 2 --no-fallback beside it: the blocking barrier alone
# The busy loop is a shell `while :; do :; done`, started before its setting
# and killed after it (and on exit). The step's threads are not pinned.
# Then it prints, per setting, the median body-steps/s of each round (the
# median of its repeats, as bench_step prints them) and the threads that ran
# each repeat's last step, and the ratios the issue's targets are about:
# 2-alone / 1-alone (target >= 1.7) and 2-busy / 1-busy (target >= 1).
# The fallback (ThreadFallback's defaults) probes one thread for 0.25 s,
# then falls back after two slow team periods of 0.25 s: the first 0.5 s or
# so of 2-busy are on 2 threads, so its repeats must be long enough that
# their median is after the decision (7 x 2000 steps of bed-disc-0 are about
# 4 s at 4e7 body-steps/s).
# The JSON of each run is kept in DIR (default runs/threads-busy). Options
# after -- go to every bench_step run (e.g. --cache DIR, or --quick for a
# check of the script: N / 5, not a benchmark). For figures, run it on an
# idle machine: what else runs is part of what it measures.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
bench=$root/build/release/benchmarks/bench_step
case_id=bed-disc-0
steps=2000
repeats=7
rounds=2
busy_cpu=1
out=runs/threads-busy
extra=()
while [[ $# -gt 0 ]]; do
    case $1 in
        --bench) bench=$2; shift ;;
        --case) case_id=$2; shift ;;
        --steps) steps=$2; shift ;;
        --repeats) repeats=$2; shift ;;
        --rounds) rounds=$2; shift ;;
        --busy-cpu) busy_cpu=$2; shift ;;
        --out) out=$2; shift ;;
        --) shift; extra=("$@"); break ;;
        -h|--help) sed -n '2,34p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "threads_busy.sh: unknown option '$1' (--help lists them)" >&2; exit 2 ;;
    esac
    shift
done
for v in steps repeats rounds; do
    if ! [[ ${!v} =~ ^[1-9][0-9]*$ ]]; then
        echo "threads_busy.sh: --$v must be a whole number >= 1, got '${!v}'" >&2
        exit 2
    fi
done
if [[ ! -x $bench ]]; then
    echo "threads_busy.sh: no bench_step at $bench: cmake --build --preset release --target bench_step -j1" >&2
    exit 2
fi
if [[ $busy_cpu != any ]]; then
    if ! command -v taskset > /dev/null; then
        echo "threads_busy.sh: taskset (util-linux) is needed to pin the busy loop; --busy-cpu any runs it unpinned" >&2
        exit 2
    fi
    if ! taskset -c "$busy_cpu" true 2> /dev/null; then
        echo "threads_busy.sh: --busy-cpu $busy_cpu: not a CPU this process may use ($(nproc) CPUs)" >&2
        exit 2
    fi
fi
if [[ $(nproc) -lt 2 ]]; then
    echo "threads_busy.sh: warning: $(nproc) CPU: the 2-thread settings share it" >&2
fi
mkdir -p "$out"

busy_pid=
stop_busy() {
    if [[ -n $busy_pid ]]; then
        kill "$busy_pid" 2> /dev/null || true
        wait "$busy_pid" 2> /dev/null || true
        busy_pid=
    fi
}
trap stop_busy EXIT
trap 'stop_busy; exit 130' INT TERM
start_busy() {
    if [[ $busy_cpu == any ]]; then
        sh -c 'while :; do :; done' &
    else
        taskset -c "$busy_cpu" sh -c 'while :; do :; done' &
    fi
    busy_pid=$!
    sleep 0.2  # the loop running before the measurement starts
}

settings=(1-alone 2-alone 1-busy 2-busy 2-busy-nofb)
echo "threads_busy.sh: $bench --case $case_id, $repeats x $steps steps, $rounds rounds, busy loop on cpu $busy_cpu"
for ((k = 1; k <= rounds; ++k)); do
    for s in "${settings[@]}"; do
        threads=${s%%-*}
        opts=(--case "$case_id" --threads "$threads" --repeats "$repeats" --steps "$steps"
              --json "$out/$s.round$k.json")
        [[ $s == *nofb ]] && opts+=(--no-fallback)
        [[ $s == *busy* ]] && start_busy
        echo "== round $k, $s: bench_step ${opts[*]} ${extra[*]}"
        "$bench" "${opts[@]}" "${extra[@]}" > "$out/$s.round$k.log" 2>&1 || {
            stop_busy
            echo "threads_busy.sh: bench_step failed; its output: $out/$s.round$k.log" >&2
            tail -5 "$out/$s.round$k.log" >&2
            exit 1
        }
        stop_busy
        grep -E "^  [0-9]+ x [0-9]+ steps: |^  threads: |^    step [0-9]+: " "$out/$s.round$k.log" | sed 's/^/   /'
    done
done

python3 - "$out" "$rounds" "${settings[@]}" << 'EOF'
import json, statistics, sys
out, rounds, settings = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
rate, used = {}, {}
for s in settings:
    rate[s], used[s] = [], []
    for k in range(1, rounds + 1):
        with open(f"{out}/{s}.round{k}.json") as f:
            c = json.load(f)["cases"][0]
        rate[s].append(c["body_steps_per_second"]["median"])
        used[s].append(c.get("threads_per_repeat", []))
print()
print(f"{'setting':<13} {'body-steps/s per round (median of repeats)':<44} threads of each repeat's last step")
for s in settings:
    print(f"{s:<13} {' '.join(f'{r:.3g}' for r in rate[s]):<44} {' | '.join(' '.join(map(str, u)) for u in used[s])}")
def ratio(a, b):
    return [x / y for x, y in zip(rate[a], rate[b])]
print()
for a, b, target in (("2-alone", "1-alone", ">= 1.7"), ("2-busy", "1-busy", ">= 1"),
                     ("2-busy-nofb", "1-busy", "(no fallback)")):
    r = ratio(a, b)
    print(f"{a} / {b}: {' '.join(f'{x:.2f}' for x in r)} per round, median {statistics.median(r):.2f}  target {target}")
EOF
