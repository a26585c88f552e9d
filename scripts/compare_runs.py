#!/usr/bin/env python3
"""Compare two run directories bit for bit: every CSV they share (all columns but the wall-clock
ones) and every frame of particles.vtkhdf (time, point coordinates, every point array).

Usage: python scripts/compare_runs.py DIR_A DIR_B [DIR_A2 DIR_B2 ...]

For a change that must not alter results (a refactoring): run the same cases with the build
before and after it, then compare. Prints one line per directory pair and every difference;
exits 1 if any pair differs, 2 on bad usage. Needs the `vtk` and `numpy` pip packages (the
test environment of scripts/setup.sh has them).
"""

import csv
import sys
from pathlib import Path

import numpy as np
import vtk
from vtkmodules.util.numpy_support import vtk_to_numpy

#: Columns that measure the machine, not the solution.
CLOCK_COLUMNS = {"wall_seconds"}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def compare_csv(a, b):
    header_a, rows_a = read_csv(a)
    header_b, rows_b = read_csv(b)
    if header_a != header_b:
        return [f"{a.name}: columns differ: {header_a} vs {header_b}"]
    if len(rows_a) != len(rows_b):
        return [f"{a.name}: {len(rows_a)} rows vs {len(rows_b)}"]
    keep = [k for k, name in enumerate(header_a) if name not in CLOCK_COLUMNS]
    for r, (x, y) in enumerate(zip(rows_a, rows_b)):
        for k in keep:
            if x[k] != y[k]:
                return [f"{a.name}: first difference at row {r + 1}, column {header_a[k]}: {x[k]} vs {y[k]}"]
    return []


def frames(path):
    reader = vtk.vtkHDFReader()
    reader.SetFileName(str(path))
    reader.Update()
    for step in range(reader.GetNumberOfSteps()):
        reader.SetStep(step)
        reader.Update()
        data = reader.GetOutput()
        arrays = {"points": vtk_to_numpy(data.GetPoints().GetData())}
        point_data = data.GetPointData()
        for k in range(point_data.GetNumberOfArrays()):
            arrays[point_data.GetArrayName(k)] = vtk_to_numpy(point_data.GetArray(k))
        time = data.GetInformation().Get(vtk.vtkDataObject.DATA_TIME_STEP())
        yield time, arrays


def compare_frames(a, b):
    problems = []
    count = 0
    for (time_a, arrays_a), (time_b, arrays_b) in zip(frames(a), frames(b), strict=True):
        count += 1
        if time_a != time_b:
            problems.append(f"frame {count - 1}: time {time_a!r} vs {time_b!r}")
        for name in sorted(set(arrays_a) | set(arrays_b)):
            x, y = arrays_a.get(name), arrays_b.get(name)
            if x is None or y is None:
                problems.append(f"frame {count - 1} (t = {time_a}): array {name} only in one run")
            elif x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                problems.append(f"frame {count - 1} (t = {time_a}): {name} differs")
        if problems:
            return problems
    return problems if count else [f"{a}: no frames"]


def compare(dir_a, dir_b):
    problems = []
    csvs = sorted({p.name for p in dir_a.glob("*.csv")} | {p.name for p in dir_b.glob("*.csv")})
    for name in csvs:
        a, b = dir_a / name, dir_b / name
        if not (a.exists() and b.exists()):
            problems.append(f"{name}: only in one run")
        else:
            problems += compare_csv(a, b)
    problems += compare_frames(dir_a / "particles.vtkhdf", dir_b / "particles.vtkhdf")
    return problems, csvs


def main(argv):
    if len(argv) < 2 or len(argv) % 2:
        print(__doc__, file=sys.stderr)
        return 2
    failed = False
    for dir_a, dir_b in zip(argv[::2], argv[1::2]):
        problems, csvs = compare(Path(dir_a), Path(dir_b))
        verdict = "DIFFERENT" if problems else "identical"
        print(f"{dir_a} vs {dir_b}: {verdict} ({', '.join(csvs)}, particles.vtkhdf)")
        for problem in problems:
            print(f"  {problem}")
        failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
