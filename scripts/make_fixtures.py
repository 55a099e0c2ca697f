#!/usr/bin/env python3
"""Write the .vtu fixtures of tests/vtu_io.rs with meshio and VTK, in every binary layout.

Usage: python3 scripts/make_fixtures.py [DIR]   (default tests/fixtures; needs meshio, vtk, numpy)

The mesh: two triangles, point field `height` (Float64), cell field `material` (Int32),
3-component point field `velocity` (Float32).
"""
import sys, os
import numpy as np
import meshio

out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures")
os.makedirs(out, exist_ok=True)
points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0]], dtype=np.float64)
cells = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
height = np.array([0.0, 0.25, -1.0 / 3.0, 1e-300], dtype=np.float64)
velocity = np.zeros((4, 3), dtype=np.float32)
velocity[1, 1] = 0.5
velocity[3, 2] = -4.0
material = np.array([7, -2], dtype=np.int32)

m = meshio.Mesh(points, [("triangle", cells)], point_data={"height": height, "velocity": velocity},
                cell_data={"material": [material]})
m.write(os.path.join(out, "meshio_binary.vtu"), binary=True, compression=None)
m.write(os.path.join(out, "meshio_zlib.vtu"), binary=True, compression="zlib")

import vtk
from vtk.util.numpy_support import numpy_to_vtk

grid = vtk.vtkUnstructuredGrid()
pts = vtk.vtkPoints()
pts.SetData(numpy_to_vtk(points, deep=True))
grid.SetPoints(pts)
for c in cells:
    ids = vtk.vtkIdList()
    for v in c:
        ids.InsertNextId(int(v))
    grid.InsertNextCell(vtk.VTK_TRIANGLE, ids)
for name, arr, target in [("height", height, grid.GetPointData()), ("velocity", velocity, grid.GetPointData()),
                          ("material", material, grid.GetCellData())]:
    a = numpy_to_vtk(arr, deep=True)
    a.SetName(name)
    target.AddArray(a)

def write(name, configure):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(os.path.join(out, name))
    w.SetInputData(grid)
    configure(w)
    assert w.Write() == 1, name

# VTK's default: appended, raw, zlib-compressed, UInt64 headers.
write("vtk_appended_raw_zlib.vtu", lambda w: None)
# Appended base64, uncompressed, UInt32 headers.
def b64(w):
    w.SetEncodeAppendedData(1)
    w.SetCompressorTypeToNone()
    w.SetHeaderTypeToUInt32()
write("vtk_appended_base64_uint32.vtu", b64)
# Inline binary, zlib, UInt32 headers.
def inline(w):
    w.SetDataModeToBinary()
    w.SetHeaderTypeToUInt32()
write("vtk_binary_zlib_uint32.vtu", inline)
print("wrote fixtures to", os.path.abspath(out))
