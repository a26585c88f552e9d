"""The example scripts run end to end at a small size and write their PNG."""

import subprocess
import sys

from conftest import CASES, DAM_BREAK_SPACING, ROOT, small_drop_toml

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def run_example(name, *args):
    command = [sys.executable, str(ROOT / "examples" / name), *map(str, args)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{' '.join(command)} failed:\n{result.stdout}\n{result.stderr}"
    return result.stdout


def assert_png(path):
    assert path.is_file(), f"{path} was not written"
    assert path.read_bytes()[:8] == PNG_SIGNATURE, f"{path} is not a PNG"


def test_dam_break_example(tmp_path):
    png = tmp_path / "plots" / "front.png"
    stdout = run_example("dam_break.py", "--spacing", DAM_BREAK_SPACING, "--end", 0.05, "--out", png)
    assert "dam_break_2d" in stdout
    assert_png(png)


def test_elliptical_drop_example(tmp_path):
    cases = [CASES / "elliptical_drop_mps.toml", CASES / "elliptical_drop_cmps.toml"]
    if not all(c.is_file() for c in cases):
        # The repository's cases are not there (yet): a small circle of the same kind instead.
        cases = []
        for method in ("mps", "cmps"):
            path = tmp_path / f"drop_{method}.toml"
            path.write_text(str(small_drop_toml(method)))
            cases.append(path)
        spacing, end = 0.05, 0.002
    else:
        spacing, end = 0.1, 0.002
    png = tmp_path / "momentum.png"
    stdout = run_example("elliptical_drop.py", "--cases", *cases, "--spacing", spacing, "--end", end, "--out", png)
    assert stdout.count("steps") == 2
    assert_png(png)


def test_elliptical_drop_example_on_a_small_circle(tmp_path):
    """The example takes any case paths: here the small drop of conftest, both methods."""
    cases = []
    for method in ("mps", "cmps"):
        path = tmp_path / f"drop_{method}.toml"
        path.write_text(str(small_drop_toml(method)))
        cases.append(path)
    png = tmp_path / "small.png"
    run_example("elliptical_drop.py", "--cases", *cases, "--end", 0.002, "--out", png)
    assert_png(png)
