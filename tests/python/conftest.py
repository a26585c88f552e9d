"""Shared fixtures of the Python binding tests: small, fast versions of the repository's cases."""

from pathlib import Path

import pytest

import cmps

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"
DAM_BREAK = CASES / "dam_break_2d.toml"

#: Coarsest spacing at which the dam break's wall and dummy layers (3.5 spacings behind the
#: wall) still fit in its domain (which starts 0.05 m behind the walls): L/11.7, ~800 particles.
DAM_BREAK_SPACING = 0.0125

#: A small 2D drop without walls or gravity: a circle of radius 0.5 m with the elliptical drop's
#: velocity field u = -10x, v = +10y (zero total momentum), ~300 particles.
SMALL_DROP = """
schema_version = 1
[meta]
name = "small_drop"
[domain]
dimension = 2
min = [-1.0, -1.5]
max = [1.0, 1.5]
[particles]
spacing = 0.05
[fluid]
gravity = [0.0, 0.0]
[[fluid.region]]
shape = "circle"
center = [0.0, 0.0]
radius = 0.5
velocity_gradient = [[-10.0, 0.0], [0.0, 10.0]]
[method]
pressure_gradient = "{method}"
[time]
end = 0.005
dt_max = 5.0e-4
"""


def small_drop(method="cmps"):
    """The small drop case with the given pressure gradient."""
    return cmps.Case.from_str(SMALL_DROP.format(method=method))


@pytest.fixture
def dam_break_case():
    """The dam break at the coarsest spacing, to t = 0.01 s (10 steps)."""
    return cmps.Case.from_toml(DAM_BREAK).with_overrides({"particles.spacing": DAM_BREAK_SPACING, "time.end": 0.01})


@pytest.fixture
def drop_case():
    """The small CMPS drop."""
    return small_drop("cmps")
