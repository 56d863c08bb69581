"""Checkpoints: the state of a running relaxation written atomically (numpy ``.npz``).

A checkpoint holds every array of :meth:`relax.engine.Engine.state_arrays`
(positions, velocities, angular velocities, box, integrator parameters and
statistics, the neighbour pairs and their tangential history) plus a JSON
header with the scene path, μ, a fingerprint of the scene parameters, the
stage reached, the wall time already spent and the input provenance.
Resuming checks the fingerprint, so a checkpoint is never continued with
another scene or μ.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from hardpack.atomic import atomic_path


def fingerprint(params: dict, mu: float, n: int) -> str:
    """A short hash of the scene parameters, μ and N."""
    text = json.dumps({k: params[k] for k in sorted(params)}, default=str) + f"|{mu!r}|{n}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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
    ValueError
        If the file is not a relax checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} not found; run without --resume first")
    with np.load(path) as data:
        if "_header" not in data.files:
            raise ValueError(f"{path}: not a relax checkpoint (no header)")
        arrays = {k: data[k] for k in data.files if k != "_header"}
        header = json.loads(bytes(data["_header"]).decode())
    return arrays, header


def default_checkpoint_path(output) -> Path:
    """``<output>.ckpt.npz`` beside the output file."""
    output = Path(output)
    return output.with_name(output.name + ".ckpt.npz")
