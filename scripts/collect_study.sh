#!/usr/bin/env bash
# Gathers the study's sweeps into results/study and refreshes the report
# (docs/reproduction.md, "The commands"): grainflow collect, the panel fields
# compressed, the claims and runs tables, the figures, and each complete
# run's fabric against its Q (scripts/fabric.py: from the run's dumps, kept as
# results/study/<sweep>/<run>/fabric.json, written once; a run restored from
# the repository has no dumps and keeps the file it came with).
#
#   scripts/collect_study.sh [GRAINFLOW]     (default: build/release/apps/grainflow)
#
# Run from the repository's root, where runs/study/lateral and
# runs/study/two_orifices are (grainflow sweep writes them).
set -euo pipefail
G=${1:-build/release/apps/grainflow}
[ -x "$G" ] || { echo "collect_study: no grainflow program at '$G'" >&2; exit 2; }
dirs=()
for d in runs/study/lateral runs/study/two_orifices; do
    [ -f "$d/sweep.json" ] && dirs+=("$d")
done
[ ${#dirs[@]} -gt 0 ] || { echo "collect_study: no sweep folder under runs/study (run grainflow sweep first)" >&2; exit 2; }
"$G" collect "${dirs[@]}" --out results/study --fields-where particles.X_db=0.5
find results/study -name fields_panel.csv -exec gzip -9 -n -f {} \;
for run in runs/study/*/runs/*/; do
    name=$(basename "$run") sweep=$(basename "$(dirname "$(dirname "$run")")")
    kept=results/study/$sweep/$name
    [ -d "$kept" ] && [ -d "$run/dumps" ] && [ ! -f "$kept/fabric.json" ] || continue
    grep -q '"complete": true' "$run/summary.json" 2>/dev/null || continue
    python3 scripts/fabric.py "$run" --json "$kept/fabric.json" > /dev/null
done
python3 scripts/claims.py results/study --update docs/reproduction.md
python3 scripts/fabric.py --report results/study --update docs/reproduction.md > /dev/null
python3 scripts/plot_study.py results/study --out docs/figures/study > /dev/null
du -sh results/study docs/figures/study
