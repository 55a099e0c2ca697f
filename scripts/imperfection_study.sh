#!/usr/bin/env bash
# Symmetry broken by physics, not by round-off (issue 30 item 4): `buckle` on the resolved ridge
# with a seeded imperfection of each amplitude and seed, and the perfect sheet. The persistent
# shape imperfection (--shape-imperfection) by default; KIND=start uses --imperfection (a
# perturbation of the resting relaxation's start, which relaxes away).
# Usage: scripts/imperfection_study.sh RIDGESIM OUTDIR LAMBDA CELLS "AMPLITUDES" "SEEDS" [ARGS…]
#   e.g. scripts/imperfection_study.sh target/release/ridgesim /tmp/imp 5.6e-4 8 "1e-6 1e-5 1e-4 1e-3" "1 2"
# Then: scripts/ridge_cells_table.py OUTDIR --markdown (one row per run, named by amplitude/seed).
set -euo pipefail
bin=$1; out=$2; lambda=$3; cells=$4; amps=$5; seeds=$6; shift 6
option=--shape-imperfection; [[ ${KIND:-shape} == start ]] && option=--imperfection
mkdir -p "$out"
run() {
  local label=$1; shift
  local dir="$out/l$lambda-n$label"
  [[ -s $dir/summary.json ]] && return 0
  local start end; start=$(date +%s.%N)
  "$bin" buckle --lambda "$lambda" --ridge-cells "$cells" "$@" --quiet --out "$dir" > "$dir.log" 2>&1 || echo "failed: $dir (see $dir.log)"
  end=$(date +%s.%N)
  echo "$lambda $label $(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')" >> "$out/seconds.txt"
}
run perfect "$@"
for a in $amps; do
  for s in $seeds; do
    run "a${a}s$s" "$option" "$a" --seed "$s" "$@"
  done
done
