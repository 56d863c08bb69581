"""Relax checkpoints: the state of a running relaxation, in the shared checkpoint layout.

A relax checkpoint is a :mod:`hardpack.checkpoint` file (format
``coordinon.checkpoint``, version 1, ``stage = "relax"``; docs/file-format.md,
"Checkpoint files").  ``/state`` holds every array of
:meth:`relax.engine.Engine.state_arrays` (positions, velocities, angular
velocities, box, integrator parameters and statistics, the neighbour pairs and
their tangential history, the forces of the last evaluation); the JSON header
holds the scene path, μ, N, a fingerprint of the scene parameters, μ, N, the
chunk length and the input packing (a hash of its positions, radii and box
bytes), the step reached, the compression stage and the wall time already
spent.  Resuming checks the fingerprint, so a checkpoint is never continued
with another scene, μ or input.  The ``.npz`` checkpoints of earlier versions
are refused with a message saying so (:func:`read_checkpoint`).
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from hardpack import checkpoint as _ckpt

#: Default checkpoint of an output ``X.h5`` (``coordinon relax``; the LS generator uses the same suffix).
CHECKPOINT_SUFFIX = ".ckpt.h5"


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
    """Write a relax checkpoint: ``arrays`` under ``/state``, ``header`` as its JSON; atomic (never half-written)."""
    _ckpt.write_checkpoint(path, "relax", arrays, header)


def read_checkpoint(path) -> tuple[dict, dict]:
    """Return ``(arrays, header)`` from a relax checkpoint file.

    Raises
    ------
    FileNotFoundError
        No such file (the message says to run without ``--resume``).
    ValueError
        (:class:`hardpack.checkpoint.CheckpointError`) If the file is not a readable relax
        checkpoint (truncated, corrupt, another format, version or stage, or an ``.npz``
        checkpoint of an older coordinon); the message names the file and the fix.
    """
    return _ckpt.read_checkpoint(path, "relax")
