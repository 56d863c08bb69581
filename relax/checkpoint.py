"""Checkpoints: the state of a running relaxation written atomically (numpy ``.npz``).

A checkpoint holds every array of :meth:`relax.engine.Engine.state_arrays`
(positions, velocities, angular velocities, box, integrator parameters and
statistics, the neighbour pairs and their tangential history) plus a JSON
header with the scene path, μ, a fingerprint of the scene parameters, μ, N,
the chunk length and the input packing (a hash of its positions, radii and box
bytes), the step reached and the wall time already spent.  Resuming checks the
fingerprint, so a checkpoint is never continued with another scene, μ or input.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np

from hardpack.atomic import atomic_path


def fingerprint(params: dict, mu: float, n: int, inputs: str = "") -> str:
    """A short hash of the scene parameters, μ, N and ``inputs`` (e.g. :func:`packing_digest`)."""
    text = json.dumps({k: params[k] for k in sorted(params)}, default=str) + f"|{mu!r}|{n}|{inputs}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def packing_digest(positions, radii, box) -> str:
    """A short hash of the bytes of a packing's positions (N, 3), radii (N,) and box (3,), as float64."""
    h = hashlib.sha256()
    for arr in (positions, radii, box):
        a = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def write_checkpoint(path, arrays: dict, header: dict) -> None:
    """Write arrays and a JSON header to ``path`` atomically (never half-written)."""
    payload = dict(arrays)
    payload["_header"] = np.frombuffer(json.dumps(header, default=str).encode(), dtype=np.uint8)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **payload)


def read_checkpoint(path):
    """Return ``(arrays, header)`` from a checkpoint file.

    Raises
    ------
    FileNotFoundError
        No such file (the message says to run without ``--resume``).
    ValueError
        If the file is not a readable relax checkpoint (truncated, corrupt,
        another format); the message names the file and the fix.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} not found: there is nothing to resume; "
                                "run without --resume to start afresh")
    fix = "delete it and run without --resume to start afresh"
    try:
        with np.load(path) as data:
            if "_header" not in data.files:
                raise ValueError(f"{path}: not a relax checkpoint (no header); {fix}")
            arrays = {k: data[k] for k in data.files if k != "_header"}
            header = json.loads(bytes(data["_header"]).decode())
    except ValueError as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: not a readable relax checkpoint ({type(exc).__name__}: {exc}); {fix}") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable relax checkpoint (truncated or corrupt: "
                         f"{type(exc).__name__}: {exc}); {fix}") from None
    if not isinstance(header, dict):
        raise ValueError(f"{path}: not a relax checkpoint (bad header); {fix}")
    return arrays, header
