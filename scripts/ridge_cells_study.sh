#!/usr/bin/env bash
# The along-ridge convergence study of the resolved-ridge mesh (issue 30, docs/model.md §3):
# `buckle` on the default mesh and with --ridge-cells n, 2n at each λ given; one summary row per
# run. Usage: scripts/ridge_cells_study.sh RIDGESIM OUTDIR "LAMBDAS" "CELLS"
#   e.g. scripts/ridge_cells_study.sh target/release/ridgesim /tmp/rc "1.25e-3 5.6e-4" "8 16"
set -euo pipefail
bin=$1; out=$2; lambdas=$3; cells=$4
mkdir -p "$out"
for l in $lambdas; do
  for n in none $cells; do
    dir="$out/l$l-n$n"
    [[ -s $dir/summary.json ]] && continue
    extra=(); [[ $n != none ]] && extra=(--ridge-cells "$n")
    start=$(date +%s.%N)
    "$bin" buckle --lambda "$l" "${extra[@]}" --quiet --out "$dir" > "$dir.log" 2>&1 || echo "failed: $l $n (see $dir.log)"
    end=$(date +%s.%N)
    echo "$l $n $(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')" >> "$out/seconds.txt"
  done
done
