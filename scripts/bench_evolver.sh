#!/usr/bin/env bash
# ridgesim vs Surface Evolver on the identical mesh, one thread each, side by side in one run
# (issue 10). For each case: ridgesim `relax --threads 1 --no-continuation` and its default
# (with continuation), then Evolver (`ridgesim export --evolver --outward`: the same mesh, the
# same outward start as relax's default) with `hessian_seek` Newton iterations until the
# gradient norm is below $EVOLVER_TOL or $EVOLVER_ITERS iterations, bounded by
# `timeout $EVOLVER_TIMEOUT`. Prints a Markdown table on stdout; logs go to $OUT.
#
# A second Evolver row starts at ridgesim's relaxed positions (warm start, $EVOLVER_WARM_ITERS
# iterations), to show how Evolver's Newton behaves next to the minimum.
#
# Usage: scripts/bench_evolver.sh [CASE ...]   CASE = 1e-3 | 1e-4 | 1e-4r7 (default: all three)
# Environment: OUT (default target/bench-evolver), EVOLVER_ITERS (100), EVOLVER_WARM_ITERS (20),
# EVOLVER_TOL (1e-6), EVOLVER_TIMEOUT (900 s).
#
# Evolver's energy is not ridgesim's: the stretching is identical (linear_elastic with the
# material form factors), the bending is star_perp_sq_mean_curvature (see src/io/evolver.rs).
# So each solver's E is that of its own functional; the column "Evolver E at ridgesim's
# minimum" evaluates Evolver's functional at ridgesim's relaxed positions (no-continuation run),
# for comparison with Evolver's own final E.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-target/bench-evolver}
ITERS=${EVOLVER_ITERS:-100}
WARM_ITERS=${EVOLVER_WARM_ITERS:-20}
TOL=${EVOLVER_TOL:-1e-6}
TMO=${EVOLVER_TIMEOUT:-900}
mkdir -p "$OUT"

if ! command -v evolver >/dev/null; then
    echo "installing evolver-nox (Debian's Surface Evolver) ..." >&2
    if [ "$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi
    $SUDO apt-get update >&2 && $SUDO apt-get install -y evolver-nox >&2
fi
cargo build --release >&2
R=target/release/ridgesim

cat > "$OUT/relax.cmd" <<CMD
gnorm := { m 0; g 1; gn := sqrt(sum(vertex, __force[1]^2+__force[2]^2+__force[3]^2)); }
quiet on
it := 0
gnorm
printf "IT %d GN %.6e E %.15g S %.15g B %.15g\n", it, gn, total_energy, stretch.value, bend.value
while gn > $TOL and it < $ITERS do { hessian_seek; it += 1; gnorm; printf "IT %d GN %.6e E %.15g S %.15g B %.15g\n", it, gn, total_energy, stretch.value, bend.value }
q
CMD
sed "s/it < $ITERS do/it < $WARM_ITERS do/" "$OUT/relax.cmd" > "$OUT/warm.cmd"
cat > "$OUT/energy.cmd" <<'CMD'
m 0
g 1
printf "IT 0 GN %.6e E %.15g S %.15g B %.15g\n", sqrt(sum(vertex, __force[1]^2+__force[2]^2+__force[3]^2)), total_energy, stretch.value, bend.value
q
CMD

now() { date +%s.%N; }
field() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
last_it() { grep '^IT ' "$1" | tail -1; }

echo "| case | nodes | solver | wall | iterations | final \|g\| | E (own functional) | stretching | bending | Evolver E at ridgesim's minimum |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(1e-3 1e-4 1e-4r7)
for c in "${cases[@]}"; do
    case $c in
        1e-3) args=(--lambda 1e-3) ;;
        1e-4) args=(--lambda 1e-4) ;;
        1e-4r7) args=(--lambda 1e-4 --resolution 7) ;;
        *) echo "unknown case $c (1e-3, 1e-4, 1e-4r7)" >&2; exit 2 ;;
    esac
    d="$OUT/$c"
    mkdir -p "$d"
    label="λ = ${args[1]}${args[3]:+, resolution ${args[3]}}"
    # ridgesim, no continuation, then its default.
    for mode in nocont default; do
        extra=()
        if [ $mode = nocont ]; then extra=(--no-continuation); fi
        t0=$(now)
        $R relax "${args[@]}" --threads 1 "${extra[@]}" --quiet --json --out "$d/ridgesim-$mode" > "$d/ridgesim-$mode.json" || true
        t1=$(now)
        j="$d/ridgesim-$mode.json"
        nodes=$(field "$j" "d['nodes']")
        wall=$(python3 -c "print(f'{$t1-$t0:.1f} s')")
        name="ridgesim relax --threads 1 ${extra[*]:-}"
        echo "| $label | $nodes | \`$name\` | $wall | $(field "$j" "d['iterations']") | $(field "$j" "f\"{d['gradient_norm']:.1e}\"") | $(field "$j" "f\"{d['energy']['total']:.10f}\"") | $(field "$j" "f\"{d['energy']['stretching']:.6f}\"") | $(field "$j" "f\"{d['energy']['bending']:.6f}\"") | |"
    done
    # Evolver's functional at ridgesim's minimum.
    $R export "${args[@]}" --evolver "$d/ridgesim-min.fe" --state "$d/ridgesim-nocont/sheet.vtu" >&2
    evolver -p1 "$d/ridgesim-min.fe" < "$OUT/energy.cmd" > "$d/evolver-at-ridgesim.log" 2>&1 || true
    at_min=$(last_it "$d/evolver-at-ridgesim.log" | awk '{printf "%.10f (\\|g\\| %.1e)", $6, $4}')
    # Evolver from the outward start, then from ridgesim's minimum.
    $R export "${args[@]}" --outward --evolver "$d/start.fe" >&2
    for run in cold warm; do
        if [ $run = cold ]; then fe="$d/start.fe"; cmd="$OUT/relax.cmd"; what="from the outward start"
        else fe="$d/ridgesim-min.fe"; cmd="$OUT/warm.cmd"; what="from ridgesim's minimum"; fi
        t0=$(now)
        status=0
        timeout "$TMO" evolver -p1 "$fe" < "$cmd" > "$d/evolver-$run.log" 2>&1 || status=$?
        t1=$(now)
        read -r _ it _ gn _ e _ s _ b <<< "$(last_it "$d/evolver-$run.log")"
        wall=$(python3 -c "print(f'{$t1-$t0:.1f} s')")
        note=""
        [ "$status" = 124 ] && note=" (timeout ${TMO} s)"
        python3 -c "import sys; sys.exit(0 if float('$gn') < float('$TOL') else 1)" || note="$note (not converged)"
        echo "| | | Evolver \`hessian_seek\` -p1, $what$note | $wall | $it | $(printf %.1e "$gn") | $(printf %.10f "$e") | $(printf %.6f "$s") | $(printf %.6f "$b") | $([ $run = cold ] && echo "$at_min" || true) |"
    done
done
