"""The declarative parameter table: errors name the parameter and the allowed values."""

import math

import pytest

from intent.params import Spec, validate

TABLE = {
    "rate": Spec(float, 0.0, 1.0, lo_open=True),
    "count": Spec(int, 1, 100),
    "flag": Spec(bool),
    "kernel": Spec("choice", choices=("gaussian", "bisquare")),
}


def test_valid_values_are_normalised():
    out = validate(TABLE, {"rate": 1, "count": 3.0, "flag": True, "kernel": "gaussian"})
    assert out == {"rate": 1.0, "count": 3, "flag": True, "kernel": "gaussian"}
    assert isinstance(out["rate"], float) and isinstance(out["count"], int)


@pytest.mark.parametrize(
    "name,value",
    [
        ("rate", 0.0),
        ("rate", 1.5),
        ("rate", math.nan),
        ("rate", "x"),
        ("count", 0),
        ("count", 2.5),
        ("count", True),
        ("flag", 1),
        ("kernel", "box"),
    ],
)
def test_bad_value_names_parameter_and_range(name, value):
    with pytest.raises(ValueError) as err:
        validate(TABLE, {name: value}, where="lwpr.")
    assert f"lwpr.{name}" in str(err.value)
    assert "expected" in str(err.value)


def test_unknown_parameter_lists_allowed():
    with pytest.raises(
        ValueError, match="unknown parameter x.*allowed are count, flag, kernel, rate"
    ):
        validate(TABLE, {"x": 1}, where="")
