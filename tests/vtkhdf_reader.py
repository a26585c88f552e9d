#!/usr/bin/env python3
"""Check a cmps particle file with VTK's own reader (vtkHDFReader), the arbiter of the VTKHDF layout.

Usage: python tests/vtkhdf_reader.py FILE.vtkhdf [EXPECTED.json]

EXPECTED.json (default: FILE with a .json extension) is written next to the file by cmps-core's
`vtk_fixture` example (tests/python/test_vtkhdf_reader.py runs both in the test suite):

    cargo run --release -p cmps-core --example vtk_fixture -- /tmp/fx
    python tests/vtkhdf_reader.py /tmp/fx/particles_2d.vtkhdf

It holds {"frames": [{"time", "position", "velocity", "pressure", "number_density", "kind",
"free_surface", "extra"}, ...]}, where the optional "extra" maps the name of each extra array a
method published to its values (float64; a list of three numbers per point for a vector). The
script reads every step, both by index (SetStep) and by time through the pipeline
(UpdateTimeStep), and compares times, point and vertex counts, every point coordinate and array
value exactly, array types and component counts. It prints each mismatch and exits 1 if there is
any (2 on bad usage). Needs the `vtk` and `numpy` pip packages.
"""

import json
import sys
from pathlib import Path

import numpy as np
import vtk
from vtkmodules.util.numpy_support import vtk_to_numpy

# name -> (VTK data type, number of components)
ARRAYS = {
    "velocity": (vtk.VTK_DOUBLE, 3),
    "pressure": (vtk.VTK_DOUBLE, 1),
    "number_density": (vtk.VTK_DOUBLE, 1),
    "kind": (vtk.VTK_UNSIGNED_CHAR, 1),
    "free_surface": (vtk.VTK_UNSIGNED_CHAR, 1),
}


class Checker:
    def __init__(self):
        self.failures = []

    def check(self, ok, message):
        if not ok:
            self.failures.append(message)
        return ok


def check_output(c, out, frame, label):
    """Compare one vtkPolyData against one expected frame."""
    if not c.check(out is not None and out.IsA("vtkPolyData"), f"{label}: output is not a vtkPolyData"):
        return
    n = len(frame["pressure"])
    c.check(out.GetNumberOfPoints() == n, f"{label}: {out.GetNumberOfPoints()} points, expected {n}")
    c.check(out.GetNumberOfVerts() == n, f"{label}: {out.GetNumberOfVerts()} vertex cells, expected {n}")
    for name, count in (("lines", out.GetNumberOfLines()), ("polys", out.GetNumberOfPolys()),
                        ("strips", out.GetNumberOfStrips())):
        c.check(count == 0, f"{label}: {count} {name}, expected none")
    if out.GetNumberOfPoints() != n:
        return
    if n > 0:
        verts = out.GetVerts()
        offsets = vtk_to_numpy(verts.GetOffsetsArray())
        connectivity = vtk_to_numpy(verts.GetConnectivityArray())
        c.check(np.array_equal(offsets, np.arange(n + 1)), f"{label}: vertex offsets {offsets.tolist()}")
        c.check(np.array_equal(connectivity, np.arange(n)),
                f"{label}: vertex connectivity {connectivity.tolist()}")
        points = vtk_to_numpy(out.GetPoints().GetData())
        expected = np.array(frame["position"], dtype=np.float64).reshape(n, 3)
        if not np.array_equal(points, expected):
            row = int(np.argwhere(points != expected)[0][0])
            c.check(False, f"{label}: point {row} is {points[row].tolist()}, expected {expected[row].tolist()}")
    point_data = out.GetPointData()
    extra = frame.get("extra", {})
    arrays = dict(ARRAYS)
    for name, values in extra.items():
        arrays[name] = (vtk.VTK_DOUBLE, 3 if values and isinstance(values[0], list) else 1)
    expected_names = sorted(arrays)
    names = sorted(point_data.GetArrayName(k) for k in range(point_data.GetNumberOfArrays()))
    c.check(names == expected_names, f"{label}: point arrays {names}, expected {expected_names}")
    for name, (vtk_type, components) in arrays.items():
        array = point_data.GetArray(name)
        if not c.check(array is not None, f"{label}: no point array {name!r}"):
            continue
        c.check(array.GetDataType() == vtk_type,
                f"{label}: {name} has VTK type {array.GetDataTypeAsString()}, expected {vtk_type}")
        c.check(array.GetNumberOfComponents() == components,
                f"{label}: {name} has {array.GetNumberOfComponents()} components, expected {components}")
        c.check(array.GetNumberOfTuples() == n, f"{label}: {name} has {array.GetNumberOfTuples()} tuples")
        if array.GetNumberOfTuples() != n or n == 0:
            continue
        got = vtk_to_numpy(array).astype(np.float64).reshape(n, components)
        want = np.array(frame[name] if name in ARRAYS else extra[name], dtype=np.float64).reshape(n, components)
        if not np.array_equal(got, want):
            row = int(np.argwhere(got != want)[0][0])
            c.check(False, f"{label}: {name}[{row}] is {got[row].tolist()}, expected {want[row].tolist()}")


def check_file(path, expected_path):
    c = Checker()
    frames = json.loads(Path(expected_path).read_text())["frames"]
    times = [f["time"] for f in frames]

    reader = vtk.vtkHDFReader()
    errors = []
    for event in ("ErrorEvent", "WarningEvent"):
        reader.AddObserver(event, lambda _obj, ev, data=None: errors.append(ev))
    if not reader.CanReadFile(str(path)):
        return [f"vtkHDFReader cannot read {path}"]
    reader.SetFileName(str(path))
    reader.UpdateInformation()

    steps = reader.GetNumberOfSteps()
    c.check(steps == len(frames), f"{steps} steps, expected {len(frames)}")
    info = reader.GetOutputInformation(0)
    key = vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    if len(frames) > 1:
        got = list(info.Get(key)) if info.Has(key) else None
        c.check(got == times, f"TIME_STEPS {got}, expected {times}")
    else:
        # VTK treats a single step as static data: no time steps advertised.
        got = list(info.Get(key) or []) if info.Has(key) else None
        c.check(got is None or got == times, f"TIME_STEPS {got}, expected none or {times}")

    for i, frame in enumerate(frames[:steps]):
        reader.SetStep(i)
        reader.Update()
        check_output(c, reader.GetOutput(), frame, f"step {i} (SetStep)")
    if len(frames) > 1:
        # Through the pipeline's time request, as ParaView's time slider does; in reverse order
        # so no step is served from the previous request.
        fresh = vtk.vtkHDFReader()
        fresh.AddObserver("ErrorEvent", lambda _obj, ev, data=None: errors.append(ev))
        fresh.SetFileName(str(path))
        for i in reversed(range(len(frames))):
            fresh.UpdateTimeStep(times[i])
            out = fresh.GetOutput()
            check_output(c, out, frames[i], f"step {i} (UpdateTimeStep({times[i]}))")
            time_array = out.GetFieldData().GetArray("Time") if out is not None else None
            if time_array is not None:
                c.check(time_array.GetValue(0) == times[i],
                        f"step {i}: field data Time {time_array.GetValue(0)}, expected {times[i]}")
    c.check(not errors, f"VTK reported {len(errors)} error/warning event(s): {sorted(set(errors))}")
    return c.failures


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    path = Path(argv[1])
    expected = Path(argv[2]) if len(argv) == 3 else path.with_suffix(".json")
    for p in (path, expected):
        if not p.is_file():
            print(f"error: {p} does not exist", file=sys.stderr)
            return 2
    failures = check_file(path, expected)
    frames = len(json.loads(expected.read_text())["frames"])
    if failures:
        print(f"FAIL {path} (VTK {vtk.vtkVersion.GetVTKVersion()}): {len(failures)} mismatch(es)")
        for f in failures:
            print(f"  {f}")
        return 1
    print(f"ok {path}: {frames} frame(s) match (VTK {vtk.vtkVersion.GetVTKVersion()})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
