"""The :class:`Packing`: the one object every stage takes and returns.

A packing is N spheres in a periodic orthorhombic box (see :mod:`hardpack.box`
for the convention), with optional velocities, optional extra per-particle
arrays, an optional contact table (added by :mod:`relax`) and a provenance
mapping ``info``.  It plays the role ASE's ``Atoms`` plays for atoms.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np

from .box import as_box, wrap


def _check_array(name: str, value, shape_tail: tuple, n: int | None, dtype=np.float64) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    arr = np.array(arr, dtype=dtype)
    expected = ("N",) + shape_tail
    if arr.ndim != len(expected) or arr.shape[1:] != shape_tail or (n is not None and arr.shape[0] != n):
        want = tuple(n if s == "N" and n is not None else s for s in expected)
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    return arr


class Packing:
    """N spheres in a periodic box.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Sphere centres, length unit.  Wrapped into ``[0, L)`` on construction.
    radii : array_like, shape (N,) or float
        Sphere radii, length unit, all finite and > 0.  A scalar means
        monodisperse.
    box : float or array_like, shape (3,)
        Periodic box edge lengths (a scalar means a cube).
    velocities : array_like, shape (N, 3), optional
        Velocities, length unit per time unit.
    info : mapping, optional
        Provenance and run metadata: package version, generator parameters,
        seed, collision count, wall time, reduced pressure history, ... Values
        must be JSON-serialisable or numpy arrays (stored as datasets).
    particle_data : mapping of str to ndarray, optional
        Extra per-particle arrays, first axis N (e.g. ``"rattler"``,
        ``"force_residual"``).  Stored under ``/particles/<name>``.
    contacts : mapping of str to ndarray, optional
        A contact table: arrays sharing a first axis M.  When present it must
        contain ``"i"`` and ``"j"`` (int64 particle indices).  Stored under
        ``/contacts/<name>``; the relax stage documents its columns.
    contacts_attrs : mapping, optional
        Scalar metadata of the contact table (e.g. ``mu``, ``pressure``).

    Notes
    -----
    All floating-point arrays are float64.  Arrays are copied on construction,
    so a Packing never aliases the caller's data.
    """

    def __init__(
        self,
        positions,
        radii,
        box,
        velocities=None,
        info: Mapping[str, Any] | None = None,
        particle_data: Mapping[str, Any] | None = None,
        contacts: Mapping[str, Any] | None = None,
        contacts_attrs: Mapping[str, Any] | None = None,
    ):
        self.box = as_box(box)
        pos = _check_array("positions", positions, (3,), None)
        n = pos.shape[0]
        if not np.all(np.isfinite(pos)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(pos), axis=1))[0])
            raise ValueError(
                f"positions: particle {bad} has a non-finite coordinate {pos[bad].tolist()}; remove or fix it"
            )
        r = np.asarray(radii, dtype=np.float64)
        if r.ndim == 0:
            r = np.full(n, float(r))
        r = _check_array("radii", r, (), n)
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            bad = int(np.flatnonzero(~(np.isfinite(r) & (r > 0)))[0])
            raise ValueError(f"radii: particle {bad} has radius {r[bad]!r}; radii must be finite and > 0")
        self.positions = wrap(pos, self.box)
        self.radii = r
        self.velocities = None
        if velocities is not None:
            v = _check_array("velocities", velocities, (3,), n)
            if not np.all(np.isfinite(v)):
                raise ValueError("velocities: contains non-finite values")
            self.velocities = v
        self.info: dict[str, Any] = copy.deepcopy(dict(info)) if info else {}
        self.particle_data: dict[str, np.ndarray] = {}
        for key, value in (particle_data or {}).items():
            arr = np.array(value)
            if arr.ndim == 0 or arr.shape[0] != n:
                raise ValueError(f"particle_data[{key!r}]: first axis must be N={n}, got shape {arr.shape}")
            self.particle_data[key] = arr
        self.contacts: dict[str, np.ndarray] | None = None
        self.contacts_attrs: dict[str, Any] = dict(contacts_attrs or {})
        if contacts is not None:
            self.set_contacts(contacts, contacts_attrs)

    # ------------------------------------------------------------------ basic
    @property
    def n(self) -> int:
        """Number of particles N."""
        return self.positions.shape[0]

    def __len__(self) -> int:
        return self.n

    @property
    def volume(self) -> float:
        """Box volume, length unit cubed."""
        return float(np.prod(self.box))

    @property
    def packing_fraction(self) -> float:
        """Volume fraction φ = Σ (4/3) π r_i³ / V (overlaps are not subtracted)."""
        return float(4.0 / 3.0 * np.pi * np.sum(self.radii**3) / self.volume)

    phi = packing_fraction

    @property
    def mean_diameter(self) -> float:
        """Mean sphere diameter 2⟨r⟩."""
        return float(2.0 * self.radii.mean())

    def set_contacts(self, contacts: Mapping[str, Any], attrs: Mapping[str, Any] | None = None) -> None:
        """Attach a contact table (arrays sharing a first axis M, with ``i`` and ``j``)."""
        table = {k: np.array(v) for k, v in contacts.items()}
        if "i" not in table or "j" not in table:
            raise ValueError("contacts: the table needs integer columns 'i' and 'j'")
        m = table["i"].shape[0]
        for k, v in table.items():
            if v.ndim == 0 or v.shape[0] != m:
                raise ValueError(f"contacts[{k!r}]: first axis must be M={m}, got shape {v.shape}")
        for k in ("i", "j"):
            if table[k].dtype.kind not in "iu":
                raise TypeError(f"contacts[{k!r}]: expected integer indices, got dtype {table[k].dtype}")
            table[k] = table[k].astype(np.int64)
            if m and (table[k].min() < 0 or table[k].max() >= self.n):
                raise ValueError(f"contacts[{k!r}]: indices must lie in [0, {self.n})")
        self.contacts = table
        if attrs is not None:
            self.contacts_attrs = dict(attrs)

    def copy(self) -> Packing:
        """A deep copy."""
        return Packing(
            self.positions,
            self.radii,
            self.box,
            self.velocities,
            self.info,
            self.particle_data,
            self.contacts,
            self.contacts_attrs,
        )

    def __repr__(self) -> str:
        box = "x".join(f"{x:.6g}" for x in self.box)
        extra = f", contacts={self.contacts['i'].shape[0]}" if self.contacts is not None else ""
        return f"Packing(n={self.n}, box={box}, phi={self.packing_fraction:.6f}{extra})"

    def __eq__(self, other) -> bool:
        # Exact equality is deliberately not offered: compare arrays with a tolerance instead.
        return NotImplemented

    __hash__ = None  # mutable container

    # --------------------------------------------------------------------- io
    def write(self, path, **kwargs) -> None:
        """Write to ``path``; the format follows from the suffix (see :mod:`hardpack.io`).

        ``.h5`` is the coordinon packing format (:mod:`hardpack.fileformat`).
        Every format is written atomically: a temporary file in the same folder
        is filled, flushed and then renamed over ``path``.
        """
        from .io import write

        write(self, path, **kwargs)

    def to_ase(self):
        """Return an :class:`ase.Atoms` with periodic cell, ``radius`` per-atom array and ``info``.

        Atoms are given the chemical symbol ``X`` (dummy); radii are stored in
        ``atoms.arrays["radius"]`` and velocities, if any, as ASE velocities.
        """
        from .export import to_ase

        return to_ase(self)

    @classmethod
    def from_ase(cls, atoms, radius_key: str = "radius") -> Packing:
        """Build a packing from an :class:`ase.Atoms` with an orthorhombic periodic cell."""
        from .export import from_ase

        return from_ase(atoms, radius_key=radius_key)
