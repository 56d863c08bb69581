"""Reading and writing packings by file suffix (ASE's ``read``/``write`` pattern).

=============  ==========================================  ======  =====
suffix         format                                      read    write
=============  ==========================================  ======  =====
``.h5``        coordinon packing, format v1 (HDF5)         yes     yes
``.data``      LAMMPS data file, ``atom_style sphere``     no      yes
``.extxyz``    extended XYZ via ASE (``radius`` column)    yes     yes
``.xyzd``      raw x y z d float64 (packing-generation)    yes     no
=============  ==========================================  ======  =====

An unknown suffix is an error, never a silent default.
"""

from __future__ import annotations

from pathlib import Path

from . import export, fileformat
from .packing import Packing

_READERS = {".h5": fileformat.read, ".hdf5": fileformat.read, ".extxyz": export.read_extxyz, ".xyzd": export.read_xyzd}
_WRITERS = {
    ".h5": fileformat.write,
    ".hdf5": fileformat.write,
    ".data": export.write_lammps_data,
    ".extxyz": export.write_extxyz,
}


def _format_of(path, table, what):
    suffix = Path(path).suffix.lower()
    if suffix not in table:
        raise ValueError(f"{path}: unknown suffix {suffix!r} for {what}; known: {', '.join(sorted(table))}")
    return table[suffix]


def read(path, **kwargs) -> Packing:
    """Read a packing; the format follows from the suffix (see the module table)."""
    return _format_of(path, _READERS, "reading")(path, **kwargs)


def write(packing: Packing, path, **kwargs) -> None:
    """Write a packing atomically; the format follows from the suffix (see the module table)."""
    return _format_of(path, _WRITERS, "writing")(packing, path, **kwargs)
