"""cmps.Case: loading, overrides, inspection, and the CaseError raised on bad input."""

import numpy as np
import pytest

import cmps
from conftest import DAM_BREAK, small_drop, small_drop_toml


def test_from_toml_and_from_str_read_the_same_case():
    from_file = cmps.Case.from_toml(DAM_BREAK)
    from_text = cmps.Case.from_str(DAM_BREAK.read_text())
    assert from_file == from_text
    assert from_file.name == "dam_break_2d"
    assert from_file.dimension == 2
    assert cmps.Case.from_toml(str(DAM_BREAK)) == from_file  # str and PathLike alike


def test_to_toml_round_trips_with_defaults_written_out():
    case = small_drop()
    text = case.to_toml()
    assert "max_iterations" in text  # a default, absent from the source text
    assert cmps.Case.from_str(text) == case


def test_get_and_to_dict():
    case = cmps.Case.from_toml(DAM_BREAK)
    assert case.get("particles.spacing") == 0.004
    assert case.get("fluid.region.0.max") == [0.146, 0.292]
    assert case.get("fluid.region.0.shape") == "box"
    assert case.get("solver.max_iterations") == 5000
    assert case.get("method.clamp_negative_pressure") is True
    d = case.to_dict()
    assert d["domain"]["dimension"] == 2
    assert d["wall"][0]["polyline"][1] == [0.0, 0.0]
    with pytest.raises(cmps.CaseError) as e:
        case.get("time.finish")
    assert e.value.key == "time.finish"


def test_overrides_convert_python_values():
    case = cmps.Case.from_toml(DAM_BREAK).with_overrides({
        "particles.spacing": 0.005,               # float
        "time.end": 1,                            # int into a float key
        "solver.max_iterations": np.int64(77),    # NumPy scalar
        "method.pressure_gradient": "cmps",       # str (quoted as TOML)
        "method.clamp_negative_pressure": False,  # bool
        "fluid.gravity": np.array([0.0, -9.8]),   # NumPy array
        "fluid.region.0.max": (0.1, 0.2),         # tuple, array item by index
        "meta.description": 'a "quoted" \\ name',
    })
    assert case.get("particles.spacing") == 0.005
    assert case.get("time.end") == 1.0
    assert case.get("solver.max_iterations") == 77
    assert case.get("method.pressure_gradient") == "cmps"
    assert case.get("method.clamp_negative_pressure") is False
    assert case.get("fluid.gravity") == [0.0, -9.8]
    assert case.get("fluid.region.0.max") == [0.1, 0.2]
    assert case.get("meta.description") == 'a "quoted" \\ name'


def test_overrides_leave_the_original_alone():
    case = cmps.Case.from_toml(DAM_BREAK)
    case.with_overrides({"particles.spacing": 0.01})
    assert case.get("particles.spacing") == 0.004


def test_malformed_toml_is_a_case_error():
    with pytest.raises(cmps.CaseError, match="line 1") as e:
        cmps.Case.from_str("schema_version = [1,")
    assert e.value.key is None
    assert isinstance(e.value, cmps.CmpsError)


def test_unknown_key_is_a_case_error_naming_it():
    text = DAM_BREAK.read_text().replace("[time]\n", "[time]\nfinish = 2.0\n")
    with pytest.raises(cmps.CaseError, match="finish"):
        cmps.Case.from_str(text)
    with pytest.raises(cmps.CaseError, match="finish"):
        cmps.Case.from_toml(DAM_BREAK).with_overrides({"time.finish": 2.0})


def test_negative_spacing_is_a_case_error_with_the_key_path():
    with pytest.raises(cmps.CaseError, match="particles.spacing") as e:
        cmps.Case.from_toml(DAM_BREAK).with_overrides({"particles.spacing": -0.01})
    assert e.value.key == "particles.spacing"
    with pytest.raises(cmps.CaseError, match="particles.spacing"):
        cmps.Case.from_str(str(small_drop_toml("mps").set("particles.spacing", -0.05)))


def test_bad_override_values_and_keys_are_case_errors():
    case = small_drop()
    with pytest.raises(cmps.CaseError, match="time.end") as e:
        case.with_overrides({"time.end": object()})
    assert e.value.key == "time.end"
    with pytest.raises(cmps.CaseError, match="method.pressure_gradient"):
        case.with_overrides({"method.pressure_gradient": "sph"})
    with pytest.raises(cmps.CaseError, match="empty segment"):
        case.with_overrides({"time..end": 1.0})
    with pytest.raises(cmps.CaseError, match="past the array"):
        case.with_overrides({"fluid.region.3.radius": 1.0})


def test_missing_case_file_is_a_case_error(tmp_path):
    with pytest.raises(cmps.CaseError, match="nothing.toml"):
        cmps.Case.from_toml(tmp_path / "nothing.toml")
