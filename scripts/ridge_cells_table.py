#!/usr/bin/env python3
"""The along-ridge convergence table (issue 30) from the buckle directories that
scripts/ridge_cells_study.sh wrote: one row per (λ, n), and the change from n to 2n; or the
imperfection table of scripts/imperfection_study.sh (rows "a<amplitude>s<seed>" against the
perfect sheet).
Usage: scripts/ridge_cells_table.py OUTDIR [--markdown]   (stdlib only)"""
import csv, json, os, sys

out = sys.argv[1]
seconds = {}
if os.path.exists(os.path.join(out, "seconds.txt")):
    for line in open(os.path.join(out, "seconds.txt")):
        fields = line.split()
        if len(fields) == 3:
            seconds[(fields[0], fields[1])] = float(fields[2])
def peak_position(run_dir, config):
    """Where the threshold's ε/(hC) peaks, from the nearer vertex, as RidgeProfile::max_ratio_position
    computes it (for summaries made before threshold.max_ratio_position existed)."""
    path = os.path.join(run_dir, "profile_threshold.csv")
    if not os.path.exists(path):
        return None
    prof = [(float(r["s"]), float(r["ratio_over_h"])) for r in csv.DictReader(open(path))]
    mid = len(prof) // 2
    midpoint_node = config.get("ridge_cells") is None  # the default mesh's midpoint segments are left out
    keep = [(s, r) for i, (s, r) in enumerate(prof) if abs(s - 0.5) <= 0.4 and not (midpoint_node and i in (mid - 1, mid))]
    if not keep:
        return None
    s = max(keep, key=lambda x: x[1])[0]
    return min(s, 1 - s)


rows = []
for name in sorted(os.listdir(out)):
    p = os.path.join(out, name, "summary.json")
    if not os.path.exists(p):
        continue
    d = json.load(open(p))
    l, n = name[1:].split("-n")
    t = d["threshold"]
    nr = d.get("new_ridges") or {}
    rows.append(dict(
        lam=float(l), lam_s=l, n=n, nodes=d["nodes"], delta_c=t["delta"], e0=d["rest"]["energy"], ec=t["energy"],
        ratio=d["energy_ratio"], gamma=d.get("gamma"), max_ratio=t["max_ratio"],
        pos=d.get("buckle_position"),
        peak_at=t.get("max_ratio_position", peak_position(os.path.join(out, name), d["config"])), new=nr.get("count") if isinstance(nr, dict) else nr,
        seconds=seconds.get((l, n), d.get("seconds", {}).get("total") if isinstance(d.get("seconds"), dict) else None)))
def order(n):
    if n == "none":
        return (0, 0, "")
    if n.isdigit():
        return (1, int(n), "")
    return (2, 0, "" if n == "perfect" else n)  # scripts/imperfection_study.sh: "perfect" first


rows.sort(key=lambda r: (-r["lam"], order(r["n"])))
md = "--markdown" in sys.argv
hdr = ["λ", "n", "nodes", "Δ_c", "E_c", "E_c/E₀", "Γ", "peak ε/(hC)", "peak at", "buckle pos", "new ridges", "s", "ΔΔ_c", "ΔE_c", "Δpeak", "Δpeak at", "Δpos"]
print("| " + " | ".join(hdr) + " |" if md else ",".join(hdr))
if md:
    print("|" + "---|" * len(hdr))
prev = {}
for r in rows:
    # n → 2n rows against the row above; imperfect rows against the perfect one.
    p = None if r["n"] in ("none", "perfect") else prev.get(r["lam_s"])
    rel = lambda k: "" if p is None or p[k] in (None, 0) or r[k] is None else f"{(r[k] - p[k]) / p[k] * 100:+.2f}%"
    diff = lambda k: "" if p is None or p[k] is None or r[k] is None else f"{r[k] - p[k]:+.3f}"
    dpos, dpeak_at = diff("pos"), diff("peak_at")
    f = lambda x, fmt: "" if x is None else format(x, fmt)
    cells = [r["lam_s"], "default" if r["n"] == "none" else r["n"], str(r["nodes"]), f(r["delta_c"], ".5e"), f(r["ec"], ".5f"),
             f(r["ratio"], ".4f"), f(r["gamma"], ".4g"), f(r["max_ratio"], ".4f"), f(r["peak_at"], ".3f"), f(r["pos"], ".3f"), str(r["new"]),
             f(r["seconds"], ".0f"), rel("delta_c"), rel("ec"), rel("max_ratio"), dpeak_at, dpos]
    print("| " + " | ".join(cells) + " |" if md else ",".join(cells))
    if r["n"].isdigit() or r["n"] == "perfect":
        prev[r["lam_s"]] = r
