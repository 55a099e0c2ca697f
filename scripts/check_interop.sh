#!/usr/bin/env bash
# Cross-check ridgesim's files with the Python VTK ecosystem: ridgesim's compressed binary .vtu
# opened by meshio and pyvista (points, triangles, fields, the ridgesim_summary field data), the
# .npy copies by numpy, buckle's path.pvd by pyvista, and a file saved again by VTK (comments
# dropped) read back by `ridgesim energy` on its own ridge (provenance from the field data).
#
# Usage: scripts/check_interop.sh            (builds release; a venv in ${VENV:-target/interop-venv}
#                                             gets meshio, vtk, pyvista, numpy from PyPI if needed)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-target/interop-venv}
PY=${PYTHON:-$VENV/bin/python}
if ! "$PY" -c "import meshio, pyvista, vtk, numpy" 2>/dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q meshio vtk pyvista numpy
  PY=$VENV/bin/python
fi
cargo build --release -q
BIN=$PWD/target/release/ridgesim
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
"$BIN" relax --lambda 1e-2 --resolution 1 --npy --quiet --out "$T/relax" > /dev/null
"$BIN" mesh --lambda 1e-2 --resolution 1 --vtu ascii --out "$T/mesh" > /dev/null
"$BIN" buckle --lambda 1e-2 --resolution 1 --pvd --quiet --out "$T/buckle" > /dev/null
"$BIN" energy --mesh "$T/relax/sheet.vtu" --json > "$T/energy.json"
"$PY" - "$T" <<'PY'
import json, sys, numpy as np, meshio, pyvista as pv
T = sys.argv[1]
summary = json.load(open(f"{T}/relax/summary.json"))
npy = f"{T}/relax/sheet_npy"
pos, tri = np.load(f"{npy}/positions.npy"), np.load(f"{npy}/triangles.npy")
m = meshio.read(f"{T}/relax/sheet.vtu")
assert np.array_equal(m.points, pos), "meshio points"
assert np.array_equal(m.cells_dict["triangle"], tri), "meshio triangles"
assert np.array_equal(np.ravel(m.cell_data["energy_density"][0]), np.load(f"{npy}/energy_density.npy"))
assert m.point_data["material"].shape == (summary["nodes"], 2)
print(f"meshio {meshio.__version__}: sheet.vtu {len(m.points)} points, {len(tri)} triangles, "
      f"{len(m.point_data)} point / {len(m.cell_data)} cell fields, identical to the .npy copies")
g = pv.read(f"{T}/relax/sheet.vtu")
assert g.n_points == summary["nodes"] and g.n_cells == summary["triangles"]
assert np.array_equal(np.asarray(g.points), pos)
s = json.loads(bytes(np.asarray(g.field_data["ridgesim_summary"], dtype=np.uint8)).decode())
assert s["energy"] == summary["energy"], "field data summary"
area = np.asarray(g.cell_data["area"])
e = float(np.sum(area * np.asarray(g.cell_data["energy_density"])))
print(f"pyvista {pv.__version__}: {g.n_points} points, {g.n_cells} cells; field data ridgesim_summary = summary.json "
      f"(E = {s['energy']['total']:.12g}); sum(area*energy_density) = {e:.12g}")
a = pv.read(f"{T}/mesh/mesh.vtu")
assert a.n_points == g.n_points
print(f"pyvista: ascii mesh.vtu {a.n_points} points")
series = pv.get_reader(f"{T}/buckle/path.pvd")
times = series.time_values
print(f"pyvista: path.pvd {len(times)} states, timestep C_P from {times[0]:g} to {times[-1]:.4g}")
assert len(times) == json.load(open(f"{T}/buckle/summary.json"))["steps"] + 1
g.save(f"{T}/resaved.vtu")  # VTK's own writer: appended raw zlib, comments dropped
PY
"$BIN" energy --mesh "$T/resaved.vtu" --json > "$T/energy2.json"
"$PY" - "$T" <<'PY'
import json, sys
T = sys.argv[1]
a, b, s = (json.load(open(f"{T}/{f}")) for f in ["energy.json", "energy2.json", "relax/summary.json"])
for e in (a, b):
    assert e["ridge"] == "from file provenance", e["ridge"]
    rel = abs(e["energy"]["total"] - s["energy"]["total"]) / s["energy"]["total"]
    assert rel <= 1e-10, rel
print(f"ridgesim energy: sheet.vtu and the VTK-resaved copy both on the file's ridge, E = {b['energy']['total']:.12g} "
      f"(summary {s['energy']['total']:.12g}), |g| = {b['gradient_norm']:.2e} (summary {s['gradient_norm']:.2e})")
print("interop OK")
PY
