"""Parameter files: the shipped set, provenance, round trips and every bad-file error."""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest
import tomli_w
from hypothesis import given
from hypothesis import strategies as st

from fahv_analysis.params import (
    ParameterFileError,
    default_parameters,
    dump_parameters,
    load_parameters,
    parameters_to_mapping,
    provenance_table,
    shipped_parameter_file,
)
from fahv_analysis.params.schema import SECTIONS

BETA = (-3.7693e5, -3.7225e4, 2.6814e4, -1.7277e4, 3.5542e4, -2.4216e3, 6.3785e3, -1.0090e2)


def _doc():
    return tomllib.loads(shipped_parameter_file().read_text())


def _write(tmp_path, doc, name="bad.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(doc))
    return path


def test_shipped_set_loads_with_provenance_for_every_value(params):
    assert params.name == "parker2007-representative"
    rows = provenance_table(params)
    assert len(rows) == len(params.provenance)
    kinds = {r["provenance"] for r in rows}
    assert kinds == {"published", "representative", "calibrated"}
    for r in rows:
        assert r["justification"].strip(), r["key"]
    # the calibrated entries are exactly C_Ni^0
    assert [r["key"] for r in rows if r["provenance"] == "calibrated"] == ["flexible.CN_0"]


def test_published_values_of_spec_3_3(params):
    assert params.mass.m == 300.0
    assert params.mass.Iyy == 5.0e5
    assert params.lift.CL_alpha == 4.6773
    assert params.moment.CM_delta_e == -1.2897
    assert params.atmosphere.rho0 == 6.7429e-5
    assert params.input_limits.phi.upper == 1.2
    assert params.envelope.qbar.lower == 200.0


def test_thrust_coefficients_equal_published_polynomial_over_reference_qbar(params):
    qstar = 0.5 * params.atmosphere.rho0 * 7846.0**2
    t = params.thrust
    coeffs = (
        t.CTphi_alpha3,
        t.CT_alpha3,
        t.CTphi_alpha2,
        t.CT_alpha2,
        t.CTphi_alpha,
        t.CT_alpha,
        t.CTphi_0,
        t.CT_0,
    )
    np.testing.assert_allclose(np.array(coeffs) * qstar, BETA, rtol=1e-14)


def test_canard_gain_is_lift_cancelling(params):
    assert params.canard.k_ec0 == pytest.approx(
        -params.lift.CL_delta_e / params.lift.CL_delta_c, rel=1e-12
    )


def test_round_trip_is_exact(tmp_path, params):
    path = dump_parameters(params, tmp_path / "copy.toml")
    again = load_parameters(path)
    assert parameters_to_mapping(again) == parameters_to_mapping(params)
    for section in SECTIONS:
        assert getattr(again, section) == getattr(params, section)
    assert again.source_file == str(path)


@given(
    scale=st.floats(0.5, 2.0),
    key=st.sampled_from(["mass.m", "geometry.S", "lift.CL_alpha", "flexible.omega", "drag.CD_0"]),
)
def test_round_trip_of_modified_sets(tmp_path_factory, scale, key):
    params = default_parameters()
    value = params.get(key)
    new = tuple(v * scale for v in value) if isinstance(value, tuple) else value * scale
    modified = params.with_values({key: new}, note="scaled in a test")
    path = dump_parameters(modified, tmp_path_factory.mktemp("rt") / "p.toml")
    again = load_parameters(path)
    assert again.get(key) == modified.get(key)
    assert again.provenance[key].note.endswith("scaled in a test")


def test_frozen(params):
    with pytest.raises(AttributeError):
        params.mass.m = 1.0  # type: ignore[misc]


# ---- every bad-file case gives one clear message naming file, key and problem -------------


def _expect(tmp_path, doc, key, problem):
    path = _write(tmp_path, doc)
    with pytest.raises(ParameterFileError) as info:
        load_parameters(path)
    msg = str(info.value)
    assert msg.startswith(str(path) + ": "), msg
    assert key in msg, msg
    assert re.search(problem, msg), msg
    assert "\n" not in msg
    return msg


def test_unknown_key(tmp_path):
    doc = _doc()
    doc["lift"]["CL_beta"] = {"value": 1.0, "provenance": "representative", "reason": "x"}
    _expect(tmp_path, doc, "lift.CL_beta", "unknown key")


def test_unknown_section(tmp_path):
    doc = _doc()
    doc["lateral"] = {}
    _expect(tmp_path, doc, "lateral", "unknown key")


def test_missing_key(tmp_path):
    doc = _doc()
    del doc["mass"]["Iyy"]
    _expect(tmp_path, doc, "mass.Iyy", "missing key")


def test_missing_section(tmp_path):
    doc = _doc()
    del doc["drag"]
    _expect(tmp_path, doc, "drag", "missing section")


def test_non_numeric_value(tmp_path):
    doc = _doc()
    doc["geometry"]["S"]["value"] = "seventeen"
    _expect(tmp_path, doc, "geometry.S", "not a number")


def test_boolean_is_not_a_number(tmp_path):
    doc = _doc()
    doc["geometry"]["S"]["value"] = True
    _expect(tmp_path, doc, "geometry.S", "not a number")


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_value(tmp_path, bad):
    doc = _doc()
    doc["lift"]["CL_0"]["value"] = bad
    _expect(tmp_path, doc, "lift.CL_0", "not finite")


@pytest.mark.parametrize(
    "section,key,value",
    [("mass", "m", 0.0), ("mass", "m", -300.0), ("mass", "Iyy", 0.0), ("mass", "Iyy", -1.0)],
)
def test_impossible_mass_and_inertia(tmp_path, section, key, value):
    doc = _doc()
    doc[section][key]["value"] = value
    _expect(tmp_path, doc, f"{section}.{key}", r"not physically possible \(must be > 0\)")


def test_impossible_frequency(tmp_path):
    doc = _doc()
    doc["flexible"]["omega"]["value"] = [20.0, 0.0, 100.0]
    _expect(tmp_path, doc, "flexible.omega[1]", r"must be > 0")


def test_impossible_damping(tmp_path):
    doc = _doc()
    doc["flexible"]["zeta"]["value"] = [0.02, -0.01, 0.02]
    _expect(tmp_path, doc, "flexible.zeta[1]", r"must be >= 0")


@pytest.mark.parametrize("lower,upper", [(1.2, 0.1), (0.5, 0.5)])
def test_reversed_limits(tmp_path, lower, upper):
    doc = _doc()
    doc["input_limits"]["phi"]["lower"] = lower
    doc["input_limits"]["phi"]["upper"] = upper
    _expect(tmp_path, doc, "input_limits.phi", "lower limit .* must be below upper limit")


def test_wrong_array_length(tmp_path):
    doc = _doc()
    doc["flexible"]["E1"]["value"] = [0.01, -0.005]
    _expect(tmp_path, doc, "flexible.E1", "wrong array length: expected 3 values, got 2")


def test_missing_provenance(tmp_path):
    doc = _doc()
    del doc["mass"]["m"]["provenance"]
    _expect(tmp_path, doc, "mass.m.provenance", "is not one of")


def test_representative_value_needs_a_reason(tmp_path):
    doc = _doc()
    del doc["lift"]["CL_delta_c"]["reason"]
    _expect(tmp_path, doc, "lift.CL_delta_c.reason", "needs its reason")


def test_published_source_must_exist(tmp_path):
    doc = _doc()
    doc["mass"]["m"]["source"] = "nowhere2020"
    _expect(tmp_path, doc, "mass.m.source", "not a key of")


def test_unit_mismatch(tmp_path):
    doc = _doc()
    doc["mass"]["m"]["unit"] = "kg"
    _expect(tmp_path, doc, "mass.m.unit", "differs from the model's unit")


def test_not_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ParameterFileError, match=re.escape(str(path)) + ": not valid TOML"):
        load_parameters(path)


def test_missing_file(tmp_path):
    with pytest.raises(ParameterFileError, match="cannot read file"):
        load_parameters(tmp_path / "none.toml")


def test_with_values_validates(params):
    with pytest.raises(ParameterFileError, match="mass.m"):
        params.with_values({"mass.m": -1.0})
    with pytest.raises(KeyError):
        params.with_values({"mass.weight": 1.0})


# ---- malformed files and values of issue 12 (section 4) ---------------------------------


@pytest.mark.parametrize("value", [9 * int("1" * 400), -(10**400), 10**309])
def test_an_integer_beyond_the_float_range_is_named(tmp_path, value):
    doc = _doc()
    doc["mass"]["m"]["value"] = value
    msg = _expect(tmp_path, doc, "mass.m", r"too large \(beyond the float range")
    assert "digits)" in msg and len(msg) < 200  # the value is shortened, not printed whole


def test_a_utf8_byte_order_mark_is_accepted(tmp_path, params):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + shipped_parameter_file().read_bytes())
    assert load_parameters(path).mass == params.mass


@pytest.mark.parametrize(
    "encoding, problem",
    [("latin-1", r"not UTF-8 text \(byte 0xe9 at offset \d+"), ("utf-16", "the file is UTF-16")],
)
def test_a_file_that_is_not_utf8_is_named(tmp_path, encoding, problem):
    text = shipped_parameter_file().read_text(encoding="utf-8")
    path = tmp_path / "other.toml"
    text = text.replace('description = "', 'description = "caf\u00e9 ', 1)
    path.write_bytes(text.encode(encoding))
    with pytest.raises(ParameterFileError) as info:
        load_parameters(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and re.search(problem, msg) and "\n" not in msg


def test_a_directory_or_a_device_is_not_a_parameter_file(tmp_path):
    with pytest.raises(ParameterFileError, match="is a directory"):
        load_parameters(tmp_path)
    with pytest.raises(ParameterFileError, match="not a regular file"):
        load_parameters("/dev/null")


def test_network_sizes_have_an_upper_bound_with_the_reason(tmp_path, gains):
    import time

    from fahv_analysis.params.gains import MAX_CENTRES, dump_gains, gains_to_mapping, load_gains

    for key, value, limit in (
        ("centres_V", 1e9, "at most 1000"),
        ("centres_V", 1001, "at most 1000"),
        ("grid_gamma_alpha", 32, "at most 31"),
        ("grid_gamma_alpha_Q", 11, "at most 10"),
    ):
        doc = gains_to_mapping(gains)
        doc["networks"][key]["value"] = value
        path = _write(tmp_path, doc, "gains.toml")
        t0 = time.perf_counter()
        with pytest.raises(ParameterFileError) as info:
            load_gains(path)
        assert time.perf_counter() - t0 < 5.0  # refused at once, nothing allocated
        msg = str(info.value)
        assert f"networks.{key}" in msg and limit in msg and f"{MAX_CENTRES} centres" in msg
        with pytest.raises(ParameterFileError, match=limit):
            gains.with_values({f"networks.{key}": value})
    # the largest sizes themselves are accepted
    big = gains.with_values({"networks.centres_V": 1000.0, "networks.grid_gamma_alpha_Q": 10.0})
    assert load_gains(dump_gains(big, tmp_path / "ok.toml")).networks == big.networks


def test_a_gain_set_name_that_is_neither_shipped_nor_a_file():
    from fahv_analysis.params.gains import load_gains

    with pytest.raises(ParameterFileError, match="'?tuned'?: not a shipped gain set"):
        load_gains("tuned")


def test_gains_have_an_upper_bound_with_the_reason(gains):
    from fahv_analysis.params.gains import MAX_GAIN

    # k_V = 1e12 made a 0.5-s fast-engine run never finish (seen in the issue-12 sweep)
    for key in ("velocity.k_V", "altitude.k_Q", "altitude.lambda_mlp"):
        with pytest.raises(ParameterFileError, match=r"at most 1e\+06 \(Table 4"):
            gains.with_values({key: 1e12})
        assert gains.with_values({key: MAX_GAIN}).get(key) == MAX_GAIN
