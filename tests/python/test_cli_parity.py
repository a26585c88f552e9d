"""A Python-driven run gives the CLI's diagnostics and particle frames for the same case.

Both drive cmps_core::scheme::any::AnySimulation through the same steps, so the numbers must agree to
round-off (in practice bitwise). Needs the `cmps` binary: $CMPS_BIN, else the release build in
$CARGO_TARGET_DIR, /root/.cache/cmps-target or target/ (`cargo build --release -p cmps-cli`).
"""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cmps
from conftest import CASES, DAM_BREAK, DAM_BREAK_SPACING, ROOT

#: Relative agreement required between CLI and Python values: the same code path gives equal
#: bits; this only leaves room for a difference in the last place.
RELATIVE_TOLERANCE = 1e-12
#: Not a result of the simulation: the step's wall-clock time.
EXCLUDED = {"wall_seconds"}


def cli_binary():
    candidates = []
    if os.environ.get("CMPS_BIN"):
        candidates.append(Path(os.environ["CMPS_BIN"]))
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "cmps")
    candidates += [Path("/root/.cache/cmps-target/release/cmps"), ROOT / "target" / "release" / "cmps"]
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    pytest.skip("no cmps binary (set CMPS_BIN or run `cargo build --release -p cmps-cli`); looked at "
                + ", ".join(str(p) for p in candidates))


def read_diagnostics(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    return header, [dict(zip(header, map(float, row))) for row in rows[1:]]


def close(a, b):
    return a == b or abs(a - b) <= RELATIVE_TOLERANCE * max(abs(a), abs(b))


def read_frame(path, index):
    """Points and point arrays of frame `index` of a VTKHDF file, read by VTK."""
    vtk = pytest.importorskip("vtk")
    from vtkmodules.util.numpy_support import vtk_to_numpy

    reader = vtk.vtkHDFReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    steps = reader.GetNumberOfSteps()
    reader.SetStep(index % steps)
    reader.Update()
    out = reader.GetOutput()
    data = {"points": vtk_to_numpy(out.GetPoints().GetData()).copy()}
    for name in ("velocity", "pressure", "number_density", "kind", "free_surface"):
        data[name] = vtk_to_numpy(out.GetPointData().GetArray(name)).copy()
    return data


@pytest.mark.parametrize("case_path, overrides", [
    (DAM_BREAK, {"particles.spacing": DAM_BREAK_SPACING, "time.end": 0.02}),
    (CASES / "elliptical_drop_cmps.toml", {"particles.spacing": 0.1, "time.end": 0.002}),
], ids=["dam_break", "elliptical_drop_cmps"])
def test_python_run_matches_the_cli(tmp_path, case_path, overrides):
    if not case_path.is_file():
        pytest.skip(f"{case_path} is not in the repository")
    binary = cli_binary()
    out = tmp_path / "cli"
    command = [str(binary), "run", str(case_path), "--out", str(out), "--end", repr(overrides["time.end"]), "-q"]
    command += [arg for key, value in overrides.items() if key != "time.end" for arg in ("--set", f"{key}={value!r}")]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, f"{' '.join(command)} failed:\n{result.stderr}"
    header, cli_rows = read_diagnostics(out / "diagnostics.csv")

    sim = cmps.Simulation(cmps.Case.from_toml(case_path).with_overrides(overrides))
    frames = tmp_path / "python"
    sim.write_frame(frames)
    rows = [sim.diagnostics()]
    while not sim.finished:
        sim.step()
        rows.append(sim.diagnostics())
    sim.write_frame(frames)
    sim.close()

    assert list(rows[0]) == header
    assert len(rows) == len(cli_rows), f"Python took {len(rows) - 1} steps, the CLI {len(cli_rows) - 1}"
    for python_row, cli_row in zip(rows, cli_rows):
        for key in header:
            if key in EXCLUDED:
                continue
            assert close(python_row[key], cli_row[key]), (
                f"step {cli_row['step']:.0f}, {key}: Python {python_row[key]!r}, CLI {cli_row[key]!r}")

    # The CLI's first and last frames are the initial and final states written from Python.
    for index in (0, -1):
        ours, theirs = read_frame(frames / "particles.vtkhdf", index), read_frame(out / "particles.vtkhdf", index)
        for name in ours:
            assert np.array_equal(ours[name], theirs[name]), f"frame {index}: {name} differs"
