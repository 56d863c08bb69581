"""Exports to other codes' formats, and the ASE bridge.

- LAMMPS data file, ``atom_style sphere`` (readable by ``read_data``).
- Extended XYZ through ASE, radii as the per-atom column ``radius``.
- Raw ``.xyzd`` records (x, y, z, d as little-endian float64), the format of
  the packing-generation code (Baranov et al.), for reading third-party packings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_path
from .packing import Packing


def write_lammps_data(packing: Packing, path, density: float = 1.0, atom_type: int = 1) -> None:
    """Write a LAMMPS data file for ``atom_style sphere``.

    Parameters
    ----------
    packing : Packing
    path : str or os.PathLike
    density : float
        Mass density given to every sphere (LAMMPS ``sphere`` style column
        ``density``), mass per length unit cubed.  LAMMPS computes each mass
        as density × (π/6) d³.
    atom_type : int
        LAMMPS atom type of every sphere.

    Notes
    -----
    Columns of the ``Atoms # sphere`` section: ``atom-ID atom-type diameter
    density x y z``.  The box is ``[0, L)`` in each direction, periodic;
    the LAMMPS input must say ``boundary p p p``.  Velocities, when present,
    go to a ``Velocities`` section (``atom-ID vx vy vz wx wy wz``) with zero
    angular velocity.
    """
    if not np.isfinite(density) or density <= 0:
        raise ValueError(f"density: must be finite and > 0, got {density!r}")
    n = packing.n
    L = [float(x) for x in packing.box]
    lines = [
        f"LAMMPS data file written by coordinon (N={n}, phi={packing.packing_fraction:.6f}); atom_style sphere",
        "",
        f"{n} atoms",
        f"{atom_type} atom types",
        "",
        f"0.0 {L[0]!r} xlo xhi",
        f"0.0 {L[1]!r} ylo yhi",
        f"0.0 {L[2]!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    ids = np.arange(1, n + 1)
    d = 2.0 * packing.radii
    density = float(density)
    # float(...)!r is the shortest string that round-trips the float64 exactly.
    body = [
        f"{i} {atom_type} {di!r} {density!r} {x!r} {y!r} {z!r}"
        for i, di, (x, y, z) in zip(ids.tolist(), d.tolist(), packing.positions.tolist())
    ]
    text = "\n".join(lines + body) + "\n"
    if packing.velocities is not None:
        vel = [
            f"{i} {vx!r} {vy!r} {vz!r} 0.0 0.0 0.0"
            for i, (vx, vy, vz) in zip(ids.tolist(), packing.velocities.tolist())
        ]
        text += "\nVelocities\n\n" + "\n".join(vel) + "\n"
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def to_ase(packing: Packing):
    """Return an :class:`ase.Atoms` (symbols ``X``, periodic orthorhombic cell, ``radius`` array)."""
    from ase import Atoms

    atoms = Atoms(symbols=["X"] * packing.n, positions=packing.positions, cell=np.diag(packing.box), pbc=True)
    atoms.new_array("radius", packing.radii.copy())
    if packing.velocities is not None:
        atoms.set_velocities(packing.velocities)
    for key, value in packing.info.items():
        if isinstance(value, (int, float, str, bool)):
            atoms.info[key] = value
    return atoms


def from_ase(atoms, radius_key: str = "radius") -> Packing:
    """Build a :class:`Packing` from an orthorhombic periodic :class:`ase.Atoms`."""
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    if not np.allclose(cell, np.diag(np.diag(cell)), atol=0.0, rtol=0.0) or not all(atoms.pbc):
        raise ValueError(
            "from_ase: only fully periodic orthorhombic cells are supported "
            "(cell must be diagonal and pbc=True in all directions)"
        )
    if radius_key not in atoms.arrays:
        raise ValueError(
            f"from_ase: atoms have no per-atom array {radius_key!r} (the sphere radii); "
            f"available arrays: {sorted(atoms.arrays)}"
        )
    info = {k: v for k, v in atoms.info.items() if isinstance(v, (int, float, str, bool))}
    vel = atoms.get_velocities() if atoms.has("momenta") else None
    return Packing(atoms.positions, atoms.arrays[radius_key], np.diag(cell), velocities=vel, info=info)


def write_extxyz(packing: Packing, path) -> None:
    """Write extended XYZ through ASE, with the per-atom column ``radius``."""
    from ase.io import write

    atoms = to_ase(packing)
    with atomic_path(path, suffix=".extxyz") as tmp:
        write(tmp, atoms, format="extxyz")


def read_extxyz(path) -> Packing:
    """Read an extended XYZ file with a ``radius`` column (as written by :func:`write_extxyz`)."""
    from ase.io import read

    return from_ase(read(path, format="extxyz"))


def read_xyzd(path, box=None, diameter: float | None = None) -> Packing:
    """Read raw ``x y z d`` float64 records (packing-generation format).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.xyzd`` file: N records of four little-endian float64 values.
    box : float or array_like of shape (3,), optional
        Box lengths.  If omitted, they are read from ``packing.nfo`` beside
        the file (line ``Dimensions: Lx Ly Lz``) or ``generation.conf``
        (line ``Packing size: Lx Ly Lz``).
    diameter : float, optional
        Override the stored diameters with this contact diameter.  The
        packing-generation code stores a diameter slightly smaller than the
        contact diameter (its final "theoretical" diameter); pass the value
        that makes the closest pair touch.

    Returns
    -------
    Packing
    """
    path = Path(path)
    raw = np.fromfile(path, dtype="<f8")
    if raw.size % 4:
        raise ValueError(f"{path}: size {raw.size * 8} bytes is not a multiple of 32 (x, y, z, d float64 records)")
    rec = raw.reshape(-1, 4)
    if box is None:
        box = _box_from_sidecar(path)
    radii = rec[:, 3] / 2.0 if diameter is None else np.full(rec.shape[0], diameter / 2.0)
    return Packing(rec[:, :3], radii, box, info={"source": str(path), "source_format": "xyzd"})


def _box_from_sidecar(path: Path):
    for name, key in (("packing.nfo", "Dimensions:"), ("generation.conf", "Packing size:")):
        side = path.parent / name
        if side.exists():
            for line in side.read_text().splitlines():
                if line.strip().startswith(key):
                    return [float(x) for x in line.split(":", 1)[1].split()[:3]]
    raise ValueError(f"{path}: box lengths not given and no packing.nfo/generation.conf beside it; pass box=")
