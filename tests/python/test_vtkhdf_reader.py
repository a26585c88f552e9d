"""VTK's own reader (vtkHDFReader) reads the VTKHDF fixtures of cmps' writer exactly as the writer was
given them (tests/vtkhdf_reader.py), and the check reports a fixture that disagrees with its file.

The fixtures come from the `vtk_fixture` example of cmps-core, built next to the `cmps` binary by
`cargo build --release --workspace --examples`: $CMPS_VTK_FIXTURE (set by scripts/test.sh, then it
must exist), else `examples/vtk_fixture` beside $CMPS_BIN, else in target/release/."""

import importlib.util
import json
import os
import subprocess
from pathlib import Path

import pytest

pytest.importorskip("vtk")

ROOT = Path(__file__).resolve().parents[2]
CMPS_BIN = Path(os.environ.get("CMPS_BIN", ROOT / "target" / "release" / "cmps"))
FIXTURE_TOOL = Path(os.environ.get("CMPS_VTK_FIXTURE", CMPS_BIN.parent / "examples" / "vtk_fixture"))
FIXTURES = ["particles_2d", "particles_3d", "particles_single", "particles_extra"]

spec = importlib.util.spec_from_file_location("vtkhdf_reader", ROOT / "tests" / "vtkhdf_reader.py")
vtkhdf_reader = importlib.util.module_from_spec(spec)
spec.loader.exec_module(vtkhdf_reader)


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory):
    if not FIXTURE_TOOL.exists():
        if "CMPS_VTK_FIXTURE" in os.environ:
            pytest.fail(f"CMPS_VTK_FIXTURE={FIXTURE_TOOL} does not exist")
        pytest.skip(f"vtk_fixture not built at {FIXTURE_TOOL} "
                    "(cargo build --release -p cmps-core --example vtk_fixture)")
    out = tmp_path_factory.mktemp("vtk_fixture")
    subprocess.run([str(FIXTURE_TOOL), str(out)], check=True)
    return out


@pytest.mark.parametrize("name", FIXTURES)
def test_vtk_reads_the_fixture_as_written(fixture_dir, name):
    path = fixture_dir / f"{name}.vtkhdf"
    assert vtkhdf_reader.check_file(path, path.with_suffix(".json")) == []


def test_a_wrong_or_missing_extra_array_is_reported(fixture_dir, tmp_path):
    path = fixture_dir / "particles_extra.vtkhdf"
    expected = json.loads(path.with_suffix(".json").read_text())
    expected["frames"][0]["extra"]["shifting"][1][0] += 1.0
    wrong = tmp_path / "wrong_extra.json"
    wrong.write_text(json.dumps(expected))
    failures = vtkhdf_reader.check_file(path, wrong)
    assert any(f.startswith("step 0 (SetStep): shifting[1] is") for f in failures), failures
    plain = json.loads(path.with_suffix(".json").read_text())
    for frame in plain["frames"]:
        del frame["extra"]
    unexpected = tmp_path / "no_extra.json"
    unexpected.write_text(json.dumps(plain))
    failures = vtkhdf_reader.check_file(path, unexpected)
    assert any("point arrays" in f for f in failures), failures


def test_a_wrong_value_is_reported(fixture_dir, tmp_path):
    path = fixture_dir / "particles_2d.vtkhdf"
    expected = json.loads(path.with_suffix(".json").read_text())
    expected["frames"][1]["pressure"][2] += 1.0
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps(expected))
    failures = vtkhdf_reader.check_file(path, wrong)
    assert any(f.startswith("step 1 (SetStep): pressure[2] is") for f in failures), failures
