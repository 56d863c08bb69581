"""Unit strings in scene files."""

import pytest

from relax.units import parse_quantity


def test_units_convert_to_si():
    assert parse_quantity("29 GPa", "pressure") == pytest.approx(29e9)
    assert parse_quantity("50 um", "length") == pytest.approx(5e-5)
    assert parse_quantity("2.5 g/cm^3", "density") == pytest.approx(2500.0)
    assert parse_quantity("1 h", "time") == 3600.0
    assert parse_quantity(1e5, "pressure") == 1e5


@pytest.mark.parametrize(
    "value, kind, match",
    [
        ("10 kHz", "pressure", "allowed units: Pa, kPa"),
        ("ten kPa", "pressure", "not a number"),
        ("10", "pressure", "<number> <unit>"),
        (True, "pressure", "boolean"),
        ([1], "length", "list"),
        (float("nan"), "time", "finite"),
    ],
)
def test_bad_units_are_rejected(value, kind, match):
    with pytest.raises((TypeError, ValueError), match=match):
        parse_quantity(value, kind)
