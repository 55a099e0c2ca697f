#!/usr/bin/env python3
"""The vertex-core split of an angle study (docs/fidelity.md row 5), from a results store.

Usage: python3 scripts/vertex_cores.py STORE [--csv FILE] [--lowest]   (standard library only)

STORE is a `ridgesim sweep` store of the buckle (or relax) protocol made by ridgesim ≥ 0.3.1,
whose summaries carry `vertex_core` (the elastic energy within r = 0.02, 0.05, 0.1, 0.2 X of the
vertices). For each λ (and flanks, resolution, vertex floor) with three or more angles it prints the exponent b of E ∝ α^b, α =
(180° − dihedral)/2, for the whole sheet, for the energy beyond each r and for the energy within
it, at rest and at threshold, and the mean share of the cores. `--csv` writes every case's split
(lambda, flanks, resolution, vertex_floor, dihedral_deg, start, state, radius, bending, stretching,
energy, fraction). Cases that differ only in their start are fitted separately, or with `--lowest`
together, keeping per angle the case with the lowest resting energy (the rest state is
multistable: at thin λ and large angles the outward start alone can miss the lowest one).
"""
import glob
import json
import math
import os
import sys


def slope(xs, ys):
    """Least-squares slope of log y against log x."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def states(summary):
    """(state, E, split) for each state the summary holds."""
    if "rest" in summary:  # buckle
        yield "rest", summary["rest"]["energy"], summary["rest"].get("vertex_core")
        t = summary.get("threshold")
        if t:
            yield "threshold", t["energy"], t.get("vertex_core")
    else:  # relax
        e = summary["energy"]
        yield "rest", e["bending"] + e["stretching"], summary.get("vertex_core")


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    store, csv_path = argv[1], argv[argv.index("--csv") + 1] if "--csv" in argv else None
    lowest = "--lowest" in argv
    cases = {}
    for path in sorted(glob.glob(os.path.join(store, "cases", "*", "summary.json"))):
        s = json.load(open(path))
        c = s["config"]
        start = s["start"] if "start" in s else s["solver"]["start"]
        group = (c["lambda"], c["flanks"], c["resolution"], c.get("vertex_floor", 0.4), "lowest" if lowest else start)
        found = list(states(s))
        if any(split is None for _, _, split in found):
            sys.exit(f"{path}: no vertex_core (made before ridgesim 0.3.1)")
        key = (group, c["dihedral_deg"])
        if key not in cases or found[0][1] < cases[key][1][0][1]:
            cases[key] = (start, found)
    rows = [(group, d, state, energy, split, start) for (group, d), (start, found) in cases.items() for state, energy, split in found]
    if csv_path:
        with open(csv_path + ".tmp", "w") as f:
            f.write("lambda,flanks,resolution,vertex_floor,dihedral_deg,start,state,radius,bending,stretching,energy,fraction\n")
            for (lam, flanks, res, floor, _), d, state, _, split, start in sorted(rows, key=lambda r: (r[0], r[1], r[2])):
                for k in split:
                    f.write(f"{lam},{flanks},{res},{floor},{d},{start},{state},{k['radius']},{k['bending']},{k['stretching']},{k['energy']},{k['fraction']}\n")
        os.replace(csv_path + ".tmp", csv_path)
    for key in sorted({r[0] for r in rows}, key=lambda k: (-k[0], k[1], k[2], -k[3], k[4])):
        lam, flanks, res, floor, start = key
        for state in ("rest", "threshold"):
            group = sorted((r for r in rows if r[0] == key and r[2] == state), key=lambda r: r[1])
            if len(group) < 3:
                continue
            alpha = [math.radians((180.0 - r[1]) / 2.0) for r in group]
            energy = [r[3] for r in group]
            starts = "/".join(sorted({r[5] for r in group}))
            parts = [f"λ = {lam:.3g} {flanks} resolution {res} floor {floor}h start {starts} {state:9s} whole {slope(alpha, energy):.3f}"]
            for i, radius in enumerate(k["radius"] for k in group[0][4]):
                core = [r[4][i]["energy"] for r in group]
                out = [e - c for e, c in zip(energy, core)]
                share = sum(c / e for c, e in zip(core, energy)) / len(core)
                parts.append(f"r {radius}: beyond {slope(alpha, out):.3f}, within {slope(alpha, core):.3f} ({100 * share:.0f}%)")
            print(" | ".join(parts))


if __name__ == "__main__":
    main(sys.argv)
