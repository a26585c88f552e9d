"""Reliability of `cmps run`, seen through VTK's own reader: the frames written before a failure
(a NaN injected by the CLI's test hook) and those of a run interrupted by SIGINT and resumed open
in vtkHDFReader as a valid time series."""

import csv
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

vtk = pytest.importorskip("vtk")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CMPS_BIN = os.environ.get("CMPS_BIN", str(ROOT / "target" / "release" / "cmps"))
CASE = ROOT / "cases" / "dam_break_2d.toml"
COARSE = ["--set", "particles.spacing=0.01", "--quiet"]
#: Exit codes of the CLI (README): a failed run, and a run stopped by SIGINT (128 + 2).
RUN_FAILED = 1
SIGINT_EXIT = 130
#: Diagnostics rows to wait for before the signal, and the longest wait for them.
ROWS_BEFORE_SIGNAL = 40
SIGNAL_WAIT_SECONDS = 60.0


@pytest.fixture(autouse=True)
def _binary():
    if not Path(CMPS_BIN).exists():
        pytest.skip(f"cmps binary not built at {CMPS_BIN}")


def read_series(path):
    """Every frame of a VTKHDF file through vtkHDFReader: (times, [point arrays by name])."""
    reader = vtk.vtkHDFReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert times is not None, f"{path}: no time steps"
    frames = []
    for step in range(len(times)):
        reader.SetStep(step)
        reader.Update()
        data = reader.GetOutput()
        point_data = data.GetPointData()
        arrays = {point_data.GetArrayName(i): vtk_to_numpy(point_data.GetArray(i)) for i in range(point_data.GetNumberOfArrays())}
        assert data.GetNumberOfPoints() == len(arrays["kind"]) == data.GetNumberOfVerts()
        frames.append(arrays)
    return list(times), frames


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_nan_is_reported_and_the_frames_before_it_open_in_vtk(tmp_path):
    probe = tmp_path / "probe"
    # One step: frames at t = 0 and at the end (VTK lists no time steps for a single frame).
    subprocess.run([CMPS_BIN, "run", str(CASE), "--out", str(probe), "--end", "0.001", *COARSE], check=True)
    _, (initial, _) = read_series(probe / "particles.vtkhdf")
    # The first fluid particle: the NaN spreads only to neighbours of larger index in its step.
    particle = int((initial["kind"] == 0).nonzero()[0][0])
    step = 25
    out = tmp_path / "nan"
    result = subprocess.run(
        [CMPS_BIN, "run", str(CASE), "--out", str(out), "--end", "0.1", "--set", "output.interval=0.005", *COARSE],
        env={**os.environ, "CMPS_TEST_INJECT_NAN": f"{step}:{particle}"},
        capture_output=True,
        text=True,
    )
    assert result.returncode == RUN_FAILED, result.stderr
    assert f"step {step} " in result.stderr and f"velocity of particle {particle} is not finite" in result.stderr, result.stderr
    times, frames = read_series(out / "particles.vtkhdf")
    assert len(times) >= 2 and all(b > a for a, b in zip(times, times[1:])), times
    for arrays in frames:
        assert all(math.isfinite(v) for v in arrays["velocity"].ravel())
    assert len(rows(out / "diagnostics.csv")) == step, "rows of steps 0 to step - 1"


def test_an_interrupted_and_resumed_run_is_one_valid_time_series(tmp_path):
    reference, out = tmp_path / "reference", tmp_path / "resumed"
    args = [str(CASE), "--end", "0.3", *COARSE]
    subprocess.run([CMPS_BIN, "run", *args, "--out", str(reference)], check=True)
    child = subprocess.Popen([CMPS_BIN, "run", *args, "--out", str(out)], stderr=subprocess.PIPE, text=True)
    started = time.monotonic()
    while not (out / "diagnostics.csv").exists() or len(rows(out / "diagnostics.csv")) < ROWS_BEFORE_SIGNAL:
        assert child.poll() is None, "the run ended before it was signalled"
        assert time.monotonic() - started < SIGNAL_WAIT_SECONDS
        time.sleep(0.002)
    child.send_signal(signal.SIGINT)
    _, stderr = child.communicate()
    assert child.returncode == SIGINT_EXIT, stderr
    # What was written before the stop is a valid series already.
    times, _ = read_series(out / "particles.vtkhdf")
    assert times[0] == 0.0 and times[-1] < 0.3
    subprocess.run([CMPS_BIN, "run", *args, "--out", str(out), "--resume"], check=True)
    times, frames = read_series(out / "particles.vtkhdf")
    ref_times, ref_frames = read_series(reference / "particles.vtkhdf")
    assert times == ref_times
    for name in ("velocity", "pressure", "number_density", "kind"):
        assert (frames[-1][name] == ref_frames[-1][name]).all(), name
    resumed, uninterrupted = rows(out / "diagnostics.csv"), rows(reference / "diagnostics.csv")
    assert [r["step"] for r in resumed] == [r["step"] for r in uninterrupted]
    assert all({k: v for k, v in a.items() if k != "wall_seconds"} == {k: v for k, v in b.items() if k != "wall_seconds"}
               for a, b in zip(resumed, uninterrupted))
