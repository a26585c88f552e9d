"""The installed package: version, exception tree, type stubs and docstrings."""

import inspect
import re
import subprocess
import sys
from pathlib import Path

import cmps

PUBLIC = ["Case", "Simulation", "StepReport", "CmpsError", "CaseError", "SolverError", "OutputError"]


def test_version_from_the_command_line():
    result = subprocess.run([sys.executable, "-c", "import cmps; print(cmps.__version__)"],
                            capture_output=True, text=True, check=True)
    assert re.fullmatch(r"\d+\.\d+\.\d+\S*", result.stdout.strip())
    assert result.stdout.strip() == cmps.__version__


def test_exception_tree():
    assert issubclass(cmps.CmpsError, Exception)
    for name in ("CaseError", "SolverError", "OutputError"):
        assert getattr(cmps, name).__mro__[1] is cmps.CmpsError, name
        assert getattr(cmps, name).__module__ == "cmps"


def test_stubs_and_py_typed_ship_with_the_package():
    package = Path(cmps.__file__).parent
    assert (package / "py.typed").is_file()
    stub = (package / "__init__.pyi").read_text()
    for name in PUBLIC + ["KIND_FLUID", "KIND_WALL", "KIND_DUMMY", "__version__"]:
        assert re.search(rf"^(class )?{name}\b", stub, re.MULTILINE), f"{name} is not in the stub"
    assert set(cmps.__all__) == set(PUBLIC + ["KIND_FLUID", "KIND_WALL", "KIND_DUMMY", "__version__"])


def test_every_public_name_has_a_docstring():
    assert cmps.__doc__
    missing = []
    for name in PUBLIC:
        obj = getattr(cmps, name)
        if not inspect.getdoc(obj):
            missing.append(name)
        for member, value in vars(obj).items():
            if not member.startswith("_") and not inspect.getdoc(value):
                missing.append(f"{name}.{member}")
    assert not missing, f"no docstring: {missing}"
