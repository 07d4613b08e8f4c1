"""The one spec type: every table's errors name the key path and the allowed values, in one
format, and a refused input changes nothing."""

import dataclasses
import math

import numpy as np
import pytest

from spec import Spec, SpecError, check_keys, validate, validate_fields

TABLE = {
    "rate": Spec(float, 0.0, 1.0, lo_open=True),
    "count": Spec(int, 1, 100),
    "flag": Spec(bool),
    "kernel": Spec("choice", choices=("gaussian", "bisquare")),
}


def test_valid_values_are_normalised():
    given = {"rate": 1, "count": 3.0, "flag": True, "kernel": "gaussian"}
    out = validate(TABLE, given)
    assert out == {"rate": 1.0, "count": 3, "flag": True, "kernel": "gaussian"}
    assert isinstance(out["rate"], float) and isinstance(out["count"], int)
    assert given["count"] == 3.0 and isinstance(given["count"], float)  # the input is untouched
    assert validate(TABLE, {"rate": np.float32(0.5)}) == {"rate": 0.5}


@pytest.mark.parametrize(
    "name,value",
    [
        ("rate", 0.0),
        ("rate", 1.5),
        ("rate", math.nan),
        ("rate", "x"),
        ("rate", "0.5"),
        ("count", 0),
        ("count", 2.5),
        ("count", True),
        ("flag", 1),
        ("kernel", "box"),
        ("kernel", ["gaussian"]),
    ],
)
def test_bad_value_names_parameter_and_range(name, value):
    with pytest.raises(SpecError) as err:
        validate(TABLE, {name: value}, where="lwpr.")
    assert str(err.value) == (
        f"lwpr.{name}: value {value!r} is not allowed; expected {TABLE[name].describe()}"
    )


def test_the_allowed_values_are_said_one_way():
    assert TABLE["rate"].describe() == "a finite number in (0, 1]"
    assert Spec("int", 1, None).describe() == "an integer in [1, inf]"
    assert Spec(float).describe() == "a finite number"
    assert TABLE["kernel"].describe() == "one of 'gaussian', 'bisquare'"
    assert Spec("path", nullable=True).describe() == "a non-empty string or null"
    assert Spec("index_or_name").check("joystick.device", "3") == 3
    with pytest.raises(SpecError, match=r"joystick\.device: value -1 is not allowed"):
        Spec("index_or_name").check("joystick.device", -1)


def test_unknown_key_lists_the_allowed_ones():
    with pytest.raises(
        SpecError, match="^x: unknown key; allowed keys are count, flag, kernel, rate$"
    ):
        validate(TABLE, {"x": 1}, where="")
    with pytest.raises(SpecError, match=r"^engine\.warp: unknown key; allowed keys are a, b$"):
        check_keys({"warp": 1}, ("b", "a"), "engine.")


def test_a_bad_spec_is_refused():
    with pytest.raises(SpecError, match="kind"):
        Spec("complex")
    with pytest.raises(SpecError, match="choices"):
        Spec("choice")


def test_validate_fields_checks_every_field_before_changing_any():
    @dataclasses.dataclass(frozen=True)
    class Pair:
        count: float = 2.0
        rate: float = 0.5

        def __post_init__(self) -> None:
            validate_fields(self, {"count": TABLE["count"], "rate": TABLE["rate"]}, "pair.")

    assert Pair().count == 2 and isinstance(Pair().count, int)
    with pytest.raises(SpecError, match=r"pair\.rate"):
        Pair(count=3.0, rate=2.0)
