"""Physical quantities in scene files: a number in SI units or a string "value unit".

Every dimensional scene value may be written either as a plain number, meaning
SI base units (Pa, m, kg/m^3, s, 1/s, m/s^2), or as a string ``"29 GPa"``,
``"50 um"``, ``"2500 kg/m^3"``.  Each quantity kind accepts a fixed set of
units; anything else is rejected with the allowed set in the message.
"""

from __future__ import annotations

import math

#: Allowed units per quantity kind, with their factor to SI.
UNITS: dict[str, dict[str, float]] = {
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "length": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "μm": 1e-6, "nm": 1e-9},
    "density": {"kg/m^3": 1.0, "kg/m3": 1.0, "g/cm^3": 1e3, "g/cm3": 1e3},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "μs": 1e-6, "min": 60.0, "h": 3600.0},
    "rate": {"1/s": 1.0, "1/ms": 1e3, "1/us": 1e6},
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0},
}

SI_NAME = {"pressure": "Pa", "length": "m", "density": "kg/m^3", "time": "s", "rate": "1/s", "acceleration": "m/s^2"}


def parse_quantity(value, kind: str) -> float:
    """Convert a scene value to SI units.

    Parameters
    ----------
    value : int, float or str
        A number (already SI) or ``"<number> <unit>"``.
    kind : str
        A key of :data:`UNITS`.

    Returns
    -------
    float
        The value in SI units (see :data:`SI_NAME`).

    Raises
    ------
    TypeError
        If ``value`` is neither a number nor a string (booleans are rejected).
    ValueError
        If the string is malformed or its unit is not one of ``UNITS[kind]``.
    """
    allowed = ", ".join(UNITS[kind])
    if isinstance(value, bool):
        raise TypeError(
            f"expected a {kind} (a number in {SI_NAME[kind]} or a string like "
            f"'1 {next(iter(UNITS[kind]))}'), got a boolean"
        )
    if isinstance(value, (int, float)):
        out = float(value)
    elif isinstance(value, str):
        parts = value.strip().split(None, 1)
        if len(parts) != 2:
            raise ValueError(f"expected '<number> <unit>' with unit one of {allowed}, got {value!r}")
        try:
            number = float(parts[0])
        except ValueError:
            raise ValueError(f"{parts[0]!r} is not a number (in {value!r})") from None
        unit = parts[1].strip()
        if unit not in UNITS[kind]:
            raise ValueError(f"unit {unit!r} is not a {kind} unit; allowed units: {allowed}")
        out = number * UNITS[kind][unit]
    else:
        raise TypeError(
            f"expected a {kind} (number in {SI_NAME[kind]} or string with unit), got {type(value).__name__}"
        )
    if not math.isfinite(out):
        raise ValueError(f"must be finite, got {value!r}")
    return out
