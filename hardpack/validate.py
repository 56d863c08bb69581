"""Python-side input helpers shared by hardpack, relax and compare: number checks, TOML lines.

Everything here runs before any work, on user input (keyword arguments, scene and sweep
files), and raises with the name of the offending field; no numba, no I/O.
"""

from __future__ import annotations

import math
import re


def as_number(name: str, value) -> float:
    """``float(value)``, or a TypeError that names the field.

    Parameters
    ----------
    name : str
        The field, first word of the message.
    value : object
        Anything ``float()`` accepts.

    Raises
    ------
    TypeError
        If ``float()`` refuses ``value`` (None included).
    """
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a number, got {value!r}") from None


def check_positive(name: str, value, allow_zero: bool = False, *, allow_none: bool = False, required: bool = False):
    """A finite number > 0 (or ≥ 0), as a float.

    Parameters
    ----------
    name : str
        The field, first word of the message.
    value : object
        Anything ``float()`` accepts.
    allow_zero : bool
        Accept 0.
    allow_none : bool
        Accept ``None`` (returned as is: "not given").
    required : bool
        Where None is not allowed, refuse it as a missing setting (ValueError
        ``"<name>: required ..."``) rather than as a value of the wrong type (TypeError):
        the keyword arguments of :func:`hardpack.generate`, whose None means "not given".

    Returns
    -------
    float, or None when ``value`` is None and that is allowed.

    Raises
    ------
    TypeError
        If ``value`` is not a number (None included, unless allowed or ``required``).
    ValueError
        If it is NaN, infinite, negative or zero (unless allowed), or None and ``required``.
    """
    bound = ">= 0" if allow_zero else "> 0"
    if value is None:
        if allow_none:
            return None
        if required:
            raise ValueError(f"{name}: required; give a finite number {bound}")
    v = as_number(name, value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name}: must be finite and {bound}, got {value!r}")
    return v


# ---------------------------------------------------------------- TOML lines
# a table header ``[a.b]`` or ``[[a.b]]`` (array of tables), optionally followed by a comment
_HEADER = re.compile(r"^\s*\[\[?\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")
# the (dotted) key of a ``key = value`` line
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-\"'.\s]+?)\s*=")


def _norm(path: str) -> str:
    """``"a" . b`` -> ``a.b``: quotes and blanks dropped (keys with dots inside quotes are not told apart)."""
    return re.sub(r"[\"'\s]", "", path)


def toml_line(text: str, dotted: str, *, anywhere: bool = False) -> int | None:
    """1-based line of the key or table ``dotted`` (``"table.sub.key"``) in TOML ``text``, or None.

    The first line, in file order, that defines it:

    - a table header ``[table.sub.key]`` (or, for a table made only of sub-tables, the
      first ``[table.sub.key.deeper]``);
    - ``key = ...`` (or ``key.deeper = ...``) inside ``[table.sub]``, or the same dotted key
      written from a parent table or the top level (``table.sub.key = ...``);
    - an inline table of an enclosing table, ``sub = { key = ... }``.

    Parameters
    ----------
    text : str
        The file's text (already parsed as valid TOML by the caller, so no key is defined twice).
    dotted : str
        Table names and key, joined by dots.
    anywhere : bool
        If nothing above is found, the first ``key = ...`` line of any table.

    Returns
    -------
    int or None
    """
    dotted = _norm(dotted)
    parts = dotted.split(".")
    key = parts[-1]
    k = r"[\"']?" + re.escape(key) + r"[\"']?"
    inline = re.compile(r"(^|[{,\s])" + k + r"\s*=")
    current = ""
    for no, line in enumerate(text.splitlines(), 1):
        m = _HEADER.match(line)
        if m:
            current = _norm(m.group(1))
            if current == dotted or current.startswith(dotted + "."):
                return no
            continue
        m = _KEY.match(line)
        if not m:
            continue
        full = (current + "." if current else "") + _norm(m.group(1))
        if full == dotted or full.startswith(dotted + "."):
            return no
        if "{" in line[m.end() :] and dotted.startswith(full + ".") and inline.search(line, m.end()):
            return no
    if anywhere:
        plain = re.compile(r"^\s*" + k + r"\s*=")
        for no, line in enumerate(text.splitlines(), 1):
            if plain.match(line):
                return no
    return None
