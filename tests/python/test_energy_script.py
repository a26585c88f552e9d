"""scripts/energy.py on a CLI run: its energies are diagnostics.csv's, and its budget sums from
one time to the next add up to the change of the total energy between them (the budget's law)."""

import csv
import subprocess
import sys

import pytest

from conftest import DAM_BREAK, DAM_BREAK_SPACING, ROOT
from test_cli_parity import cli_binary

#: energy.py prints energies to 6 decimals [J/m]: six rounded values enter each comparison.
PRINT_ROUNDING = 6 * 0.5e-6
TIMES = [0.02, 0.05, 0.08]
#: energy.py prints times to 4 decimals; the run's steps (Δt = 1 ms) land on these times.
TIME_ROUNDING = 0.5e-4
#: The predictor's and the pressure's sums must exceed the rounding this many times over, so
#: that leaving one of them out could not pass unseen.
SIGNIFICANT = 100


def test_budget_sums_to_the_change_of_energy(tmp_path):
    out = tmp_path / "run"
    command = [str(cli_binary()), "run", str(DAM_BREAK), "--out", str(out), "--end", "0.08", "-q",
               "--set", f"particles.spacing={DAM_BREAK_SPACING}"]
    subprocess.run(command, check=True, capture_output=True, timeout=120)
    script = [sys.executable, str(ROOT / "scripts" / "energy.py"), str(out), "--budget",
              "--times", ",".join(map(str, TIMES)), "-o", str(tmp_path / "budget.png")]
    pytest.importorskip("matplotlib")
    printed = subprocess.run(script, check=True, capture_output=True, text=True, timeout=120).stdout
    lines = [line.split(",") for line in printed.splitlines() if line and line[0].isdigit()]
    assert [float(line[0]) for line in lines] == pytest.approx(TIMES, abs=TIME_ROUNDING)
    with open(out / "diagnostics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    potential_0 = float(rows[0]["potential_energy"])
    for line in lines:
        row = min(rows, key=lambda r: abs(float(r["time"]) - float(line[0])))
        assert float(line[1]) == pytest.approx(float(row["kinetic_energy"]), abs=PRINT_ROUNDING)
        assert float(line[2]) == pytest.approx(float(row["potential_energy"]) - potential_0, abs=PRINT_ROUNDING)
    for before, after in zip(lines, lines[1:]):
        change = float(after[3]) - float(before[3])
        stages = sum(float(x) for x in after[4:8])
        assert min(abs(float(x)) for x in after[4:7:2]) > SIGNIFICANT * PRINT_ROUNDING, "the predictor and the pressure must move"
        assert stages == pytest.approx(change, abs=PRINT_ROUNDING)
    assert (tmp_path / "budget.png").stat().st_size > 0
