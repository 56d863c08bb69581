"""Input checks shared by the analysis classes (run before any work)."""

from __future__ import annotations

# the number check is shared with hardpack and relax; importable from here as before
from hardpack.validate import check_positive  # noqa: F401


def as_packing(obj):
    """Return ``obj`` if it is a :class:`hardpack.Packing`, read it if it is a path."""
    from hardpack import Packing, read

    if isinstance(obj, Packing):
        return obj
    if isinstance(obj, (str, bytes)) or hasattr(obj, "__fspath__"):
        return read(obj)
    raise TypeError(f"packing: expected a hardpack.Packing or a file path, got {type(obj).__name__}")


def check_distinct(packing, rel_tol: float = 1e-5) -> None:
    """Raise if two centres (nearly) coincide.

    Two centres closer than ``rel_tol`` × ℓ, with ℓ = (V/N)^(1/3) the mean
    spacing, count as coincident.  voro++ (inside freud, which also rounds
    positions to single precision) treats centres closer than ~3e-6 ℓ as
    duplicates and then terminates the whole process, so this check runs
    before any Voronoi computation; 1e-5 ℓ leaves a margin.

    Raises
    ------
    ValueError
        Naming the first coincident pair and the fix.
    """
    from scipy.spatial import cKDTree

    if packing.n < 2:
        return
    ell = (packing.volume / packing.n) ** (1.0 / 3.0)
    eps = rel_tol * ell
    tree = cKDTree(packing.positions, boxsize=packing.box)
    pairs = tree.query_pairs(r=eps, output_type="ndarray")
    if pairs.shape[0]:
        a, b = (int(x) for x in sorted(pairs[0]))
        raise ValueError(
            f"positions: particles {a} and {b} coincide (centres closer than {eps:.3g} = "
            f"{rel_tol:g} × mean spacing; {pairs.shape[0]} such pair(s)); "
            "remove duplicate particles before analysis"
        )


class NotComputedError(AttributeError):
    """A result property was read before ``compute()``."""


def need(obj, attr: str):
    """Return ``obj.<attr>`` or raise a clear error if ``compute()`` has not run."""
    value = getattr(obj, attr, None)
    if value is None:
        raise NotComputedError(f"{type(obj).__name__}: call compute(packing) before reading this result")
    return value
