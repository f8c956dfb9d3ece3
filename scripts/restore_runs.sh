#!/usr/bin/env bash
# Restores a sweep's finished runs from the repository into its sweep folder,
# so that its manifest skips them (`grainflow run --continue` finds them
# complete) and `grainflow collect` gives the same rows (docs/sweeps.md,
# "Continuing a sweep in another session").
#
#   scripts/restore_runs.sh KEPT DIR
#
# KEPT: a folder of kept runs written by `grainflow collect` (for example
# results/study/lateral: one folder per point with summary.json, scene.json,
# timeseries.csv, derived.json). DIR: the sweep folder written by
# `grainflow sweep` (for example runs/study/lateral). Only complete runs are
# restored; a run folder already in DIR is left alone.
set -euo pipefail
if [ $# -ne 2 ]; then
    echo "usage: $0 KEPT DIR" >&2
    exit 2
fi
kept=$1 dir=$2
[ -d "$kept" ] || { echo "restore_runs: '$kept' is not a folder" >&2; exit 2; }
[ -f "$dir/sweep.json" ] || { echo "restore_runs: '$dir' has no sweep.json (run grainflow sweep first)" >&2; exit 2; }
restored=0 skipped=0
for run in "$kept"/*/; do
    name=$(basename "$run")
    [ -f "$run/summary.json" ] || continue
    [ -f "$dir/scenes/$name.json" ] || { echo "restore_runs: $name is not a point of $dir: left out" >&2; continue; }
    grep -q '"complete": true' "$run/summary.json" || continue
    if [ -e "$dir/runs/$name" ]; then
        skipped=$((skipped + 1))
        continue
    fi
    mkdir -p "$dir/runs/$name.restoring" "$dir/logs"
    for f in summary.json scene.json timeseries.csv derived.json; do
        [ -f "$run/$f" ] && cp "$run/$f" "$dir/runs/$name.restoring/"
    done
    mv "$dir/runs/$name.restoring" "$dir/runs/$name"
    echo 0 > "$dir/logs/$name.status"
    restored=$((restored + 1))
done
echo "restore_runs: $restored runs restored into $dir/runs, $skipped already there"
