#!/usr/bin/python3
"""Reads flexdem's VTK output with VTK itself and checks it against expected values.

Usage: read_vtk.py DIR

DIR holds the .vtp/.pvd files and expected.json written by tests/unit/io/test_vtk.cpp. Values
are compared exactly: the JSON holds shortest round-trip decimals and the VTK arrays are binary
Float64/Int64, so any difference is a real error. Exits non-zero on any mismatch, on any error
or warning VTK reports while reading, and when VTK cannot be imported: a test that silently
skips would hide a broken writer.
"""
import json
import os
import sys
import xml.etree.ElementTree as ET

try:
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
except ImportError as e:  # pragma: no cover - the failure itself is the point
    print(f"read_vtk.py: cannot import VTK/numpy ({e}); install python3-vtk9 and python3-numpy",
          file=sys.stderr)
    sys.exit(2)

failures = []


def check(ok, message):
    if not ok:
        failures.append(message)
    return ok


def read_polydata(path):
    if not check(os.path.isfile(path), f"{path}: missing"):
        return None
    # VTK reports problems through its output window instead of raising; capture them (a fresh
    # window per file, so one bad file is not blamed on the next) and fail on any of them.
    log = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(log)
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    messages = log.GetOutput()
    if not check(not messages, f"{path}: VTK reported:\n{messages}"):
        return None
    return reader.GetOutput()


def check_arrays(path, data, expected, n_tuples, what):
    for name, spec in expected.items():
        array = data.GetArray(name)
        if not check(array is not None, f"{path}: no {what} array '{name}'"):
            continue
        components = spec["components"]
        check(array.GetNumberOfComponents() == components,
              f"{path}: '{name}' has {array.GetNumberOfComponents()} components, "
              f"expected {components}")
        check(array.GetNumberOfTuples() == n_tuples,
              f"{path}: '{name}' has {array.GetNumberOfTuples()} tuples, expected {n_tuples}")
        values = vtk_to_numpy(array).ravel().tolist()
        check(values == spec["values"], f"{path}: '{name}' is {values}, expected {spec['values']}")


def check_particles(directory, spec):
    path = os.path.join(directory, spec["file"])
    poly = read_polydata(path)
    if poly is None:
        return
    n = spec["n"]
    check(poly.GetNumberOfPoints() == n, f"{path}: {poly.GetNumberOfPoints()} points, want {n}")
    check(poly.GetNumberOfVerts() == n, f"{path}: {poly.GetNumberOfVerts()} verts, want {n}")
    points = vtk_to_numpy(poly.GetPoints().GetData())
    check(points.dtype == np.float64, f"{path}: points are {points.dtype}, expected float64")
    check(points.ravel().tolist() == spec["points"], f"{path}: point coordinates differ")
    check(vtk_to_numpy(poly.GetPointData().GetArray("id")).dtype == np.int64,
          f"{path}: id is not Int64")
    check_arrays(path, poly.GetPointData(), spec["point_data"], n, "point")


def check_bonds(directory, spec):
    path = os.path.join(directory, spec["file"])
    poly = read_polydata(path)
    if poly is None:
        return
    m = spec["n"]
    check(poly.GetNumberOfPoints() == spec["n_points"],
          f"{path}: {poly.GetNumberOfPoints()} points, expected {spec['n_points']}")
    check(poly.GetNumberOfLines() == m, f"{path}: {poly.GetNumberOfLines()} lines, expected {m}")
    lines = poly.GetLines()
    connectivity = vtk_to_numpy(lines.GetConnectivityArray()).tolist()
    offsets = vtk_to_numpy(lines.GetOffsetsArray()).tolist()
    check(connectivity == spec["lines"], f"{path}: line connectivity {connectivity}")
    check(offsets == list(range(0, 2 * m + 1, 2)), f"{path}: line offsets {offsets}")
    check_arrays(path, poly.GetCellData(), spec["cell_data"], m, "cell")
    tension = vtk_to_numpy(poly.GetCellData().GetArray("tension"))
    normal = vtk_to_numpy(poly.GetCellData().GetArray("normal_force_N"))
    check((normal == -tension).all(), f"{path}: normal_force_N is not -tension")


def check_empty(directory, files):
    for name in files:
        path = os.path.join(directory, name)
        poly = read_polydata(path)
        if poly is not None:
            check(poly.GetNumberOfPoints() == 0, f"{path}: expected no points")
            check(poly.GetNumberOfCells() == 0, f"{path}: expected no cells")


def check_pvd(directory, spec):
    path = os.path.join(directory, spec["file"])
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        check(False, f"{path}: cannot parse: {e}")
        return
    check(root.tag == "VTKFile" and root.get("type") == "Collection",
          f"{path}: root is <{root.tag} type={root.get('type')}>, expected a VTKFile Collection")
    datasets = root.findall("./Collection/DataSet")
    times = [float(d.get("timestep")) for d in datasets]
    files = [d.get("file") for d in datasets]
    check(times == spec["times"], f"{path}: timesteps {times}, expected {spec['times']}")
    check(files == spec["files"], f"{path}: files {files}, expected {spec['files']}")
    for name in files:
        # Entries are relative to the .pvd, as ParaView resolves them.
        poly = read_polydata(os.path.join(os.path.dirname(path), name))
        if poly is not None:
            check(poly.GetNumberOfPoints() > 0, f"{path}: {name} has no points")


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    directory = sys.argv[1]
    with open(os.path.join(directory, "expected.json")) as f:
        expected = json.load(f)
    check_particles(directory, expected["particles"])
    check_bonds(directory, expected["bonds"])
    check_empty(directory, expected["empty"])
    check_pvd(directory, expected["pvd"])
    for message in failures:
        print(f"read_vtk.py: {message}", file=sys.stderr)
    if failures:
        return 1
    print(f"read_vtk.py: {directory}: all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
