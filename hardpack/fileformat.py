"""The coordinon packing file, format version 1 (HDF5).

Layout (documented for users in ``docs/file-format.md``)::

    /                       attrs: format="coordinon.packing", format_version=1,
                                   coordinon_version, created (ISO 8601 UTC)
    /box                    group, attrs: lengths (3,) float64, periodic (3,) bool,
                                   origin (3,) float64 = 0
    /particles/position     (N, 3) float64, wrapped into [0, L)
    /particles/radius       (N,)   float64
    /particles/velocity     (N, 3) float64, optional
    /particles/<name>       (N, ...) any extra per-particle array, optional
    /contacts/<name>        (M, ...) contact table, optional; has i, j (int64)
                            attrs: scalar metadata of the table
    /provenance             group, attrs: json (a JSON object, the scalar part
                            of Packing.info); datasets: array-valued info entries

Readers ignore groups and datasets they do not know, so later stages may add
groups without a version change.  A change that breaks readers increments
``format_version``.
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np

from ._version import __version__
from .atomic import atomic_path
from .packing import Packing

FORMAT = "coordinon.packing"
FORMAT_VERSION = 1


class FormatError(ValueError):
    """A file is not a coordinon packing file of a version this reader understands."""


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _split_info(info: dict):
    scalars, arrays = {}, {}
    for key, value in info.items():
        if isinstance(value, np.ndarray):
            arrays[key] = value
        else:
            scalars[key] = _jsonable(value)
    try:
        text = json.dumps(scalars, allow_nan=True)
    except TypeError as exc:
        raise TypeError(f"info: values must be JSON-serialisable or numpy arrays ({exc})") from None
    return text, arrays


def write(packing: Packing, path, compression: str | None = None) -> None:
    """Write ``packing`` to ``path`` atomically (temporary file + rename).

    Parameters
    ----------
    packing : Packing
    path : str or os.PathLike
        Destination, conventionally with suffix ``.h5``.
    compression : {None, "gzip", "lzf"}
        HDF5 dataset compression for the particle and contact arrays.
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"write: expected a Packing, got {type(packing).__name__}")
    info_json, info_arrays = _split_info(packing.info)
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["coordinon_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            box = f.create_group("box")
            box.attrs["lengths"] = packing.box
            box.attrs["periodic"] = np.ones(3, dtype=bool)
            box.attrs["origin"] = np.zeros(3)
            parts = f.create_group("particles")
            parts.create_dataset("position", data=packing.positions, compression=compression)
            parts.create_dataset("radius", data=packing.radii, compression=compression)
            if packing.velocities is not None:
                parts.create_dataset("velocity", data=packing.velocities, compression=compression)
            for key, arr in packing.particle_data.items():
                if key in ("position", "radius", "velocity"):
                    raise ValueError(f"particle_data: name {key!r} is reserved")
                parts.create_dataset(key, data=arr, compression=compression)
            if packing.contacts is not None:
                cg = f.create_group("contacts")
                for key, arr in packing.contacts.items():
                    cg.create_dataset(key, data=arr, compression=compression)
                for key, value in packing.contacts_attrs.items():
                    cg.attrs[key] = value
            prov = f.create_group("provenance")
            prov.attrs["json"] = info_json
            for key, arr in info_arrays.items():
                prov.create_dataset(key, data=arr)


def check_format(f: h5py.File, path) -> int:
    """Raise :class:`FormatError` unless ``f`` is a coordinon packing of a supported version."""
    fmt = f.attrs.get("format")
    if isinstance(fmt, bytes):
        fmt = fmt.decode()
    if fmt != FORMAT:
        raise FormatError(
            f"{path}: not a coordinon packing file (root attribute format={fmt!r}, "
            f"expected {FORMAT!r}); convert it with hardpack.Packing and Packing.write"
        )
    raw = f.attrs.get("format_version")
    if raw is None:
        raise FormatError(
            f"{path}: root attribute format_version is missing; the file is incomplete "
            f"(a coordinon packing has format_version={FORMAT_VERSION})"
        )
    if isinstance(raw, np.ndarray) and raw.shape == ():
        raw = raw[()]
    if isinstance(raw, (bool, np.bool_)) or not isinstance(raw, (int, np.integer)):
        raise FormatError(
            f"{path}: root attribute format_version={raw!r} is not an integer "
            f"(this coordinon reads format_version={FORMAT_VERSION}); the file is damaged or "
            "was not written by coordinon"
        )
    version = int(raw)
    if version != FORMAT_VERSION:
        raise FormatError(
            f"{path}: packing format_version {version} is not supported by this coordinon "
            f"({__version__}), which reads version {FORMAT_VERSION}; upgrade coordinon or re-export the file"
        )
    return version


def read(path) -> Packing:
    """Read a coordinon packing file (format version 1).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Packing

    Raises
    ------
    FormatError
        If the file is another format or an unsupported version.
    FileNotFoundError
        If ``path`` does not exist.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such packing file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{path}: not an HDF5 file ({exc}); expected a coordinon packing (.h5)") from None
    with f:
        check_format(f, path)
        try:
            box = np.asarray(f["box"].attrs["lengths"], dtype=np.float64)
            parts = f["particles"]
            positions = parts["position"][...]
            radii = parts["radius"][...]
        except KeyError as exc:
            raise FormatError(f"{path}: missing required entry {exc}; the file is incomplete") from None
        velocities = parts["velocity"][...] if "velocity" in parts else None
        extra = {k: parts[k][...] for k in parts if k not in ("position", "radius", "velocity")}
        contacts = contacts_attrs = None
        if "contacts" in f:
            contacts = {k: f["contacts"][k][...] for k in f["contacts"]}
            contacts_attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f["contacts"].attrs.items()}
        info = {}
        if "provenance" in f:
            prov = f["provenance"]
            text = prov.attrs.get("json", "{}")
            try:
                info = json.loads(text.decode() if isinstance(text, bytes) else text)
            except (TypeError, ValueError) as exc:  # JSONDecodeError, UnicodeDecodeError, not a string
                raise FormatError(
                    f"{path}: /provenance attribute json is not valid JSON ({exc}); the provenance "
                    "is damaged: rewrite it (hardpack.Packing.info, then Packing.write) or "
                    "regenerate the file"
                ) from None
            if not isinstance(info, dict):
                raise FormatError(
                    f"{path}: /provenance attribute json holds a {type(info).__name__}, expected "
                    "a JSON object; rewrite the provenance or regenerate the file"
                )
            for k in prov:
                info[k] = prov[k][...]
    if positions.ndim != 2 or positions.shape[0] == 0:
        raise FormatError(
            f"{path}: /particles/position holds no spheres (shape {positions.shape}); a packing needs N ≥ 1 spheres"
        )
    try:
        return Packing(
            positions,
            radii,
            box,
            velocities=velocities,
            info=info,
            particle_data=extra,
            contacts=contacts,
            contacts_attrs=contacts_attrs,
        )
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"{path}: {exc}") from None
