"""End to end: `cmps run` writes particles.vtkhdf that VTK's own vtkHDFReader reads as a time
series whose frames agree with diagnostics.csv (an independent output channel)."""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

vtk = pytest.importorskip("vtk")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CMPS_BIN = os.environ.get("CMPS_BIN", str(ROOT / "target" / "release" / "cmps"))


def test_cli_frames_open_in_vtk_and_match_diagnostics(tmp_path):
    if not Path(CMPS_BIN).exists():
        pytest.skip(f"cmps binary not built at {CMPS_BIN}")
    out = tmp_path / "run"
    subprocess.run(
        [CMPS_BIN, "run", str(ROOT / "cases" / "dam_break_2d.toml"), "--out", str(out), "--end", "0.05",
         "--set", "particles.spacing=0.01", "--set", "output.interval=0.01", "--quiet"],
        check=True,
    )
    with open(out / "diagnostics.csv") as f:
        rows = list(csv.DictReader(f))
    reader = vtk.vtkHDFReader()
    reader.SetFileName(str(out / "particles.vtkhdf"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert times is not None and len(times) >= 6, f"expected >= 6 frames, got {times}"
    assert times[0] == 0.0 and abs(times[-1] - 0.05) < 1e-9
    assert all(b > a for a, b in zip(times, times[1:]))
    by_time = {float(r["time"]): r for r in rows}
    for step, t in enumerate(times):
        reader.SetStep(step)
        reader.Update()
        data = reader.GetOutput()
        kind = vtk_to_numpy(data.GetPointData().GetArray("kind"))
        velocity = vtk_to_numpy(data.GetPointData().GetArray("velocity"))
        pressure = vtk_to_numpy(data.GetPointData().GetArray("pressure"))
        assert data.GetNumberOfVerts() == data.GetNumberOfPoints() == len(kind)
        assert velocity.shape == (len(kind), 3) and np.all(velocity[:, 2] == 0.0)
        assert np.all(pressure >= 0.0)
        row = by_time[t]
        fluid = kind == 0
        assert fluid.sum() == int(row["fluid_particles"])
        # The same momentum from the frame as in the CSV (mass = rho l0^2).
        mass = 1000.0 * 0.01**2
        momentum_y = mass * velocity[fluid, 1].sum()
        assert abs(momentum_y - float(row["momentum_y"])) <= 1e-9 * max(1.0, abs(momentum_y))
