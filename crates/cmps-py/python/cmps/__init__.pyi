"""Type stubs of cmps: MPS and CMPS (Khayyer & Gotoh 2008) incompressible free-surface flow."""

import os
from typing import Any, Callable, Final, Mapping, Optional, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__version__: Final[str]
"""Version of the cmps package (the Cargo version of the workspace)."""

KIND_FLUID: Final[int]
"""Value of ``Simulation.kind`` for fluid particles (0)."""
KIND_WALL: Final[int]
"""Value of ``Simulation.kind`` for wall particles, the first wall layer solved in the PPE (1)."""
KIND_DUMMY: Final[int]
"""Value of ``Simulation.kind`` for dummy particles behind a wall (2)."""

class CmpsError(Exception):
    """Base class of every error raised by cmps."""

class CaseError(CmpsError):
    """Bad input: a case that cannot be read or has an invalid value, a bad override, or an
    array set from Python that the simulation rejects."""

    key: Optional[str]
    """The key path at fault (e.g. ``"particles.spacing"``), or None when the message names the
    line instead (TOML syntax, unknown key)."""

class SolverError(CmpsError):
    """A run that failed: the pressure solve did not converge, a value became non-finite, the
    time step fell below ``time.dt_min``, or no fluid is left."""

    step: int
    """The step that failed."""
    time: float
    """Simulated time [s] of the failure."""

class OutputError(CmpsError):
    """Writing or reading an output file failed (the message names the file)."""

_OverrideValue = Union[bool, int, float, str, "list[Any]", "tuple[Any, ...]", "dict[str, Any]", np.generic, np.ndarray]

@final
class Case:
    """A validated case: what to simulate and how. Immutable; ``with_overrides`` returns a new
    one."""

    @staticmethod
    def from_toml(path: Union[str, "os.PathLike[str]"]) -> "Case":
        """Reads and validates a case file (TOML). Raises CaseError if the file cannot be read,
        does not parse, has an unknown key or an invalid value."""
    @staticmethod
    def from_str(text: str) -> "Case":
        """Parses and validates case text (TOML). Raises CaseError like ``from_toml``."""
    def with_overrides(self, overrides: Mapping[str, _OverrideValue]) -> "Case":
        """A new case with values replaced, e.g. ``{"particles.spacing": 0.005, "time.end": 0.2}``.

        Keys are dotted paths as in the case file (integers index arrays:
        ``"fluid.region.0.max"``); values are bool, int, float, str, lists of these or dicts. The
        result is validated like a case file; raises CaseError naming the key otherwise."""
    def to_toml(self) -> str:
        """The case as TOML text, every default written out (what ``case.toml`` of a CLI run
        holds)."""
    def to_dict(self) -> "dict[str, Any]":
        """The case as nested dicts and lists, every default filled in."""
    def get(self, key: str) -> Any:
        """The value at a dotted key path, e.g. ``case.get("particles.spacing")``. Raises
        CaseError if there is no such key."""
    @property
    def name(self) -> str:
        """``meta.name``."""
    @property
    def dimension(self) -> int:
        """``domain.dimension``: 2 or 3."""
    def __eq__(self, value: object, /) -> bool: ...

@final
class StepReport:
    """What one step did: the diagnostics.csv row of the step. Each field of the row is an
    attribute (integers as int, reals as float, vectors as tuples); ``fields()`` lists them with
    what each holds, and ``to_dict()`` gives the row by columns.

    The properties below are the fields as ``fields()`` describes them (a test keeps the two
    alike)."""

    @property
    def step(self) -> int:
        """Step number (0 for the initial state)."""
    @property
    def time(self) -> float:
        """Simulated time after the step [s]."""
    @property
    def dt(self) -> float:
        """Time step taken [s] (0 for the initial state)."""
    @property
    def fluid_particles(self) -> int:
        """Fluid particles in the domain."""
    @property
    def removed_particles(self) -> int:
        """Fluid particles removed so far (left the domain, or got into a resting tank's wall or box)."""
    @property
    def momentum(self) -> Tuple[float, ...]:
        """Linear momentum G = Σ mᵢuᵢ of the fluid [kg m/s], one entry per axis."""
    @property
    def angular_momentum(self) -> Tuple[float, ...]:
        """Angular momentum H = Σ rᵢ × mᵢuᵢ about the origin [kg m²/s]: (z,) in 2D, (x, y, z) in 3D."""
    @property
    def kinetic_energy(self) -> float:
        """Kinetic energy of the fluid [J]."""
    @property
    def potential_energy(self) -> float:
        """Potential energy of the fluid, Σ −mᵢ g·rᵢ, zero at the origin [J]."""
    @property
    def energy_explicit(self) -> float:
        """Change of the fluid's kinetic + potential energy in the predictor (gravity, viscosity) [J]."""
    @property
    def energy_collision(self) -> float:
        """Change of the fluid's energy in the collision stage (guard or DS) [J]."""
    @property
    def energy_pressure(self) -> float:
        """Change of the fluid's energy in the pressure correction, moving walls' work included [J]."""
    @property
    def energy_removed(self) -> float:
        """Minus the energy of the fluid particles that left the domain in the step [J]."""
    @property
    def energy_shifting(self) -> float:
        """Change of the fluid's energy in the particle shifting [J]."""
    @property
    def max_speed(self) -> float:
        """Largest fluid speed [m/s]."""
    @property
    def surface_particles(self) -> int:
        """Fluid particles on the free surface."""
    @property
    def cg_iterations(self) -> int:
        """Conjugate-gradient iterations of the pressure solve."""
    @property
    def cg_residual(self) -> float:
        """Relative residual ‖Ap − b‖/‖b‖ the pressure solve reached."""
    @property
    def wall_seconds(self) -> float:
        """Wall-clock seconds of the step."""
    @staticmethod
    def fields() -> "dict[str, str]":
        """The fields of a report, in the order of the columns of diagnostics.csv: a dict from
        each attribute's name to what it holds."""
    def to_dict(self) -> "dict[str, Union[int, float]]":
        """The report as a dict with the columns of diagnostics.csv as keys."""

@final
class Simulation:
    """A running simulation of a Case, in 2D or 3D. Particle arrays are copies: read them after a
    step; set ``velocities`` to change the fluid's velocities."""

    def __new__(cls, case: Case) -> "Simulation":
        """Builds the initial particles of ``case`` (fluid regions, walls, dummy layers). Raises
        CaseError if the case cannot be simulated (e.g. no fluid particle, particles outside the
        domain)."""
    def step(self) -> StepReport:
        """Advances one time step (the GIL is released meanwhile) and returns its StepReport.
        Raises SolverError if the step fails."""
    def run(
        self,
        until: Optional[float] = None,
        callback: Optional[Callable[[StepReport], Optional[bool]]] = None,
        every: int = 100,
    ) -> StepReport:
        """Steps until ``until`` seconds (default and at most ``time.end`` of the case) and
        returns the StepReport of the last step (of the current state if no step was needed).

        The GIL is released during each step, and Ctrl-C stops the run between steps.
        ``callback(report)`` is called after every ``every`` steps and after the last one; other
        Python code (including this simulation's properties) may run inside it, and returning
        False stops the run. Raises SolverError if a step fails."""
    def diagnostics(self) -> "dict[str, Union[int, float]]":
        """The diagnostics of the last step (or of the initial state) as a dict with the columns
        of the CLI's diagnostics.csv as keys, in the same order."""
    def write_frame(self, directory: Union[str, "os.PathLike[str]"], append: bool = False) -> str:
        """Appends the current state as one frame to ``directory``/particles.vtkhdf (the CLI's
        VTKHDF layout) and returns the file's path.

        The directory is created if needed. The first call for a directory replaces any file
        there (unless ``append`` is True and the file exists: frames are then added after its
        own); later calls for the same directory append to the file, which stays open until
        ``close()``, a call for another directory, or the end of the simulation. Raises
        OutputError."""
    def close(self) -> None:
        """Closes the particle file of ``write_frame``, if one is open. Frames are flushed as
        they are written, but HDF5 locks a file open for writing: close it before reading it
        (e.g. with VTK) in this process or letting another Simulation write there."""
    @property
    def time(self) -> float:
        """Simulated time [s]."""
    @property
    def step_count(self) -> int:
        """Steps taken."""
    @property
    def dimension(self) -> int:
        """2 or 3."""
    @property
    def particle_count(self) -> int:
        """Number of particles (fluid, wall and dummy); fluid leaving the domain is removed."""
    def __len__(self) -> int:
        """Number of particles, as ``particle_count``."""
    @property
    def finished(self) -> bool:
        """Whether the simulated time has reached ``time.end`` of the case."""
    @property
    def case(self) -> Case:
        """The case being run."""
    @property
    def positions(self) -> npt.NDArray[np.float64]:
        """Positions [m], float64 array of shape (N, D) (a copy)."""
    @property
    def velocities(self) -> npt.NDArray[np.float64]:
        """Velocities [m/s], float64 array of shape (N, D) (a copy).

        Setting it replaces the fluid velocities before the next step: the new array must have
        shape (N, D), finite values, and the current velocities of wall and dummy particles;
        CaseError otherwise."""
    @velocities.setter
    def velocities(self, value: npt.ArrayLike) -> None: ...
    @property
    def pressure(self) -> npt.NDArray[np.float64]:
        """Pressure [Pa] of the last solve, float64 array of shape (N,)."""
    @property
    def number_density(self) -> npt.NDArray[np.float64]:
        """Particle number density (at the last evaluation), float64 array of shape (N,)."""
    @property
    def kind(self) -> npt.NDArray[np.uint8]:
        """Particle kinds, uint8 array of shape (N,): KIND_FLUID, KIND_WALL or KIND_DUMMY."""
    @property
    def free_surface(self) -> npt.NDArray[np.bool_]:
        """Whether each particle was on the free surface (p = 0) in the last solve, shape (N,)."""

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
