"""hardpack: hard-sphere packings -- the data model, the file format and the LS generator.

Public API
----------
Packing
    The packing object shared by every stage.
read, write
    File I/O by suffix (``.h5`` is the coordinon format v1).
generate
    Lubachevsky–Stillinger jamming (:mod:`hardpack.generator`).
near_pairs, find_rattlers, coordination
    Contact geometry helpers.
"""

from ._version import __version__
from .fileformat import FORMAT, FORMAT_VERSION, FormatError
from .io import read, write
from .neighbors import near_pairs
from .packing import Packing
from .rattlers import coordination, find_rattlers

__all__ = [
    "Packing",
    "read",
    "write",
    "generate",
    "near_pairs",
    "find_rattlers",
    "coordination",
    "FormatError",
    "FORMAT",
    "FORMAT_VERSION",
    "__version__",
]


def __getattr__(name):
    # The generator pulls in numba; import it only when it is asked for.
    if name == "generate":
        from .generator import generate

        return generate
    raise AttributeError(f"module 'hardpack' has no attribute {name!r}")
