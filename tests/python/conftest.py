"""Shared fixtures of the Python binding tests: small, fast versions of the repository's cases."""

import json
from pathlib import Path

import pytest

import cmps

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "cases"
DAM_BREAK = CASES / "dam_break_2d.toml"

#: Coarsest spacing at which the dam break's wall and dummy layers (3.5 spacings behind the
#: wall) still fit in its domain (which starts 0.05 m behind the walls): L/11.7, ~800 particles.
DAM_BREAK_SPACING = 0.0125



def toml_value(value):
    """A Python number, string, bool or (nested) list as a TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(toml_value, value)) + "]"
    raise TypeError(f"no TOML value for {value!r}")


class CaseToml:
    """A case file built key by key, as the Rust fixtures' builder (crates/cmps-test-support): the
    smallest valid case (schema version, domain, spacing, end time, a fluid region), then what a
    fixture adds; every other key takes its default. ``str()`` gives the TOML text."""

    def __init__(self, domain_min, domain_max, spacing, end):
        self.tables = {}
        self.regions = []
        self.set("domain.dimension", len(domain_min)).set("domain.min", domain_min).set("domain.max", domain_max)
        self.set("particles.spacing", spacing).set("time.end", end)

    def fluid_box(self, min, max):
        self.regions.append({"shape": "box", "min": min, "max": max})
        return self

    def fluid_circle(self, center, radius):
        self.regions.append({"shape": "circle", "center": center, "radius": radius})
        return self

    def set(self, key, value):
        """Sets ``table.key`` to a Python value; ``fluid.region.KEY`` is a key of the last region."""
        if key.startswith("fluid.region."):
            self.regions[-1][key.removeprefix("fluid.region.")] = value
        else:
            table, name = key.rsplit(".", 1)
            self.tables.setdefault(table, {})[name] = value
        return self

    def __str__(self):
        def table(header, keys):
            return [header] + [f"{k} = {toml_value(v)}" for k, v in keys.items()]
        first = [t for t in self.tables if t in ("meta", "domain", "particles", "fluid")]
        lines = ["schema_version = 1"]
        for name in first:
            lines += table(f"[{name}]", self.tables[name])
        for region in self.regions:
            lines += table("[[fluid.region]]", region)
        for name in (t for t in self.tables if t not in first):
            lines += table(f"[{name}]", self.tables[name])
        return "\n".join(lines) + "\n"


def small_drop_toml(method="cmps"):
    """A small 2D drop without walls or gravity: a circle of radius 0.5 m with the elliptical
    drop's velocity field u = -10x, v = +10y (zero total momentum), ~300 particles, with the given
    pressure gradient."""
    return (CaseToml([-1.0, -1.5], [1.0, 1.5], 0.05, 0.005)
            .set("meta.name", "small_drop")
            .set("fluid.gravity", [0.0, 0.0])
            .fluid_circle([0.0, 0.0], 0.5)
            .set("fluid.region.velocity_gradient", [[-10.0, 0.0], [0.0, 10.0]])
            .set("method.pressure_gradient", method)
            .set("time.dt_max", 5.0e-4))


def small_drop(method="cmps"):
    """The small drop case with the given pressure gradient."""
    return cmps.Case.from_str(str(small_drop_toml(method)))


@pytest.fixture
def dam_break_case():
    """The dam break at the coarsest spacing, to t = 0.01 s (10 steps)."""
    return cmps.Case.from_toml(DAM_BREAK).with_overrides({"particles.spacing": DAM_BREAK_SPACING, "time.end": 0.01})


@pytest.fixture
def drop_case():
    """The small CMPS drop."""
    return small_drop("cmps")
