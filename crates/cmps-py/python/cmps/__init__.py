"""MPS and CMPS (Khayyer & Gotoh 2008) incompressible free-surface particle flow.

A thin layer over the Rust solver ``cmps-core``: the same case files, numbers and output files
as the ``cmps`` command.

    >>> import cmps
    >>> case = cmps.Case.from_toml("cases/dam_break_2d.toml")
    >>> case = case.with_overrides({"particles.spacing": 0.01, "time.end": 0.05})
    >>> sim = cmps.Simulation(case)
    >>> report = sim.run()
    >>> sim.positions.shape == (sim.particle_count, 2)
    True

Errors are ``CaseError`` (bad input, ``key`` names the key path), ``SolverError`` (a failed
run) and ``OutputError`` (files), all ``CmpsError``.
"""

from ._cmps import (
    KIND_DUMMY,
    KIND_FLUID,
    KIND_WALL,
    Case,
    CaseError,
    CmpsError,
    OutputError,
    Simulation,
    SolverError,
    StepReport,
    __version__,
)

__all__ = [
    "Case",
    "Simulation",
    "StepReport",
    "CmpsError",
    "CaseError",
    "SolverError",
    "OutputError",
    "KIND_FLUID",
    "KIND_WALL",
    "KIND_DUMMY",
    "__version__",
]
