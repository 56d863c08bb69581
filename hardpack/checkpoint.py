"""Checkpoint files of both stages (format ``coordinon.checkpoint``, version 1): write a state, read it back.

One HDF5 layout for the LS generator (``stage = "ls"``) and the relaxer
(``stage = "relax"``), documented in docs/file-format.md ("Checkpoint files")
beside the packing format::

    /                 attrs  format = "coordinon.checkpoint", format_version = 1,
                             stage = "ls" | "relax", coordinon_version, created,
                             json = the stage's header (a JSON object of scalars)
    /state/<name>     the stage's arrays, bytes as given (no compression, no conversion)

A stage owns the names under ``/state`` and the keys of the header; this
module owns the envelope (format, version, stage) and the atomic write, so a
file at its final path is always a whole checkpoint.  Reading checks the
envelope first and names the file and the fix in every refusal: a checkpoint
that is not HDF5 (truncated, empty, garbage), another ``format`` (e.g. a packing
file given as a checkpoint), another ``format_version``, another stage, or a
relax checkpoint of the numpy ``.npz`` kind that coordinon wrote before this
layout.
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import numpy as np

from ._version import __version__
from .atomic import atomic_path

#: The ``format`` attribute of every checkpoint file.
CHECKPOINT_FORMAT = "coordinon.checkpoint"
#: The layout version this module writes and reads (docs/file-format.md, "Checkpoint files").
CHECKPOINT_VERSION = 1
#: The stages that write checkpoints, and the name a message gives each.
STAGES = {"ls": "LS", "relax": "relax"}
#: The fix a refusal suggests unless the caller gives its own.
DEFAULT_FIX = "delete it and run without --resume to start afresh"

_ZIP_MAGIC = b"PK\x03\x04"  # numpy .npz files are zip archives
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


class CheckpointError(ValueError):
    """A file that cannot be resumed from: not a checkpoint, another version or another stage.

    The message names the file, what was found and the fix.
    """


def _check_stage(stage: str) -> str:
    if stage not in STAGES:
        raise ValueError(f"checkpoint stage: expected one of {sorted(STAGES)}, got {stage!r}")
    return stage


def _text(value):
    """An HDF5 string attribute as ``str`` (h5py returns ``bytes`` for some writers)."""
    return value.decode() if isinstance(value, bytes) else value


def write_checkpoint(path, stage: str, arrays: dict, header: dict) -> None:
    """Write a checkpoint atomically: the file at ``path`` is the old one or this whole one.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its folder must exist.  The suffix is free (``.ckpt.h5`` by convention).
    stage : {"ls", "relax"}
        The stage whose state this is.
    arrays : dict of str -> array_like
        Written to ``/state/<name>`` with their dtype and shape (empty arrays included);
        read back bit for bit.
    header : dict
        JSON-serialisable scalars of the stage (``str()`` is used for other objects, e.g. paths;
        NaN and infinities are kept as JSON's ``NaN`` / ``Infinity``).
    """
    import h5py

    _check_stage(stage)
    text = json.dumps(header, default=str)
    with atomic_path(path, suffix=".h5") as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = CHECKPOINT_FORMAT
            f.attrs["format_version"] = CHECKPOINT_VERSION
            f.attrs["stage"] = stage
            f.attrs["coordinon_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            f.attrs["json"] = text
            group = f.create_group("state")
            for name, value in arrays.items():
                group.create_dataset(name, data=np.asarray(value))


def read_checkpoint(path, stage: str, *, fix: str = DEFAULT_FIX) -> tuple[dict, dict]:
    """Read a checkpoint written by :func:`write_checkpoint` for ``stage``.

    Parameters
    ----------
    path : str or os.PathLike
    stage : {"ls", "relax"}
        The stage expected; a checkpoint of the other stage is refused.
    fix : str
        What a refusal tells the user to do (default: delete it and run without ``--resume``).

    Returns
    -------
    arrays : dict of str -> ndarray
        ``/state/<name>``, as written.
    header : dict
        The JSON header, as written.

    Raises
    ------
    FileNotFoundError
        No such file: there is nothing to resume.
    CheckpointError
        (a ValueError) The file is not a readable checkpoint (truncated, corrupt, not HDF5), has
        another format, version or stage, or is an ``.npz`` relax checkpoint of an older
        coordinon; the message names the file, what it found, and ``fix``.
    """
    import h5py

    name = STAGES[_check_stage(stage)]
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"checkpoint {str(path)!r} not found: there is nothing to resume; run without --resume to start afresh"
        )
    with open(path, "rb") as fh:
        magic = fh.read(8)
    if magic.startswith(_ZIP_MAGIC):
        raise CheckpointError(
            f"{path}: a numpy .npz checkpoint, written by a coordinon older than checkpoint "
            f"format {CHECKPOINT_FORMAT!r} version {CHECKPOINT_VERSION}; it cannot be resumed: "
            f"{fix}"
        )
    if magic != _HDF5_MAGIC:
        raise CheckpointError(
            f"{path}: not a readable {name} checkpoint (not HDF5: truncated, empty or another kind of file); {fix}"
        )
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise CheckpointError(
            f"{path}: not a readable {name} checkpoint (truncated or corrupt: {exc}); {fix}"
        ) from None
    with f:
        try:
            fmt, version, found = (_text(f.attrs.get(k)) for k in ("format", "format_version", "stage"))
        except (OSError, KeyError, TypeError) as exc:  # a damaged attribute table
            raise CheckpointError(
                f"{path}: not a readable {name} checkpoint (truncated or corrupt: {exc}); {fix}"
            ) from None
        if fmt != CHECKPOINT_FORMAT:
            # e.g. a packing file given as the checkpoint: say so, and do not suggest deleting it
            raise CheckpointError(
                f"{path}: not a {name} checkpoint (format {fmt!r}, expected "
                f"{CHECKPOINT_FORMAT!r}); check the checkpoint path (a packing file is not "
                "one), or run without --resume"
            )
        if not isinstance(version, (int, np.integer)) or int(version) != CHECKPOINT_VERSION:
            shown = int(version) if isinstance(version, (int, np.integer)) else repr(version)
            raise CheckpointError(
                f"{path}: a checkpoint of format_version {shown}; this coordinon reads "
                f"version {CHECKPOINT_VERSION} only; {fix}"
            )
        if found != stage:
            shown = STAGES.get(found, repr(found))
            raise CheckpointError(
                f"{path}: a checkpoint of the {shown} stage (stage {found!r}), not of the "
                f"{name} stage; give this run's own checkpoint, or {fix}"
            )
        try:
            header = json.loads(_text(f.attrs["json"]))
            arrays = {key: np.asarray(ds[()]) for key, ds in f["state"].items()}
        except (KeyError, TypeError, ValueError, OSError) as exc:
            raise CheckpointError(
                f"{path}: not a readable {name} checkpoint (incomplete or damaged: {type(exc).__name__}: {exc}); {fix}"
            ) from None
    if not isinstance(header, dict):
        raise CheckpointError(f"{path}: not a readable {name} checkpoint (its json header is not an object); {fix}")
    return arrays, header


def checkpoint_header(path) -> dict | None:
    """A checkpoint's header (its stage's scalars, e.g. ``steps`` and ``wall_time_s``) with
    ``"stage"`` added, read without its arrays; None where there is no readable checkpoint of
    this format.  A guide for progress lines and estimates only: :func:`read_checkpoint` decides
    what resumes."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if _text(f.attrs.get("format")) != CHECKPOINT_FORMAT:
                return None
            header = json.loads(_text(f.attrs["json"]))
            stage = _text(f.attrs.get("stage"))
    except (OSError, KeyError, TypeError, ValueError, AttributeError):
        return None
    return dict(header, stage=stage) if isinstance(header, dict) else None


def checkpoint_wall_s(path) -> float:
    """Seconds the run behind a checkpoint had spent when it was written (its header's
    ``wall_time_s``), read without its arrays; 0.0 where there is no readable checkpoint of this
    format (a guide for progress estimates only: :func:`read_checkpoint` decides what resumes)."""
    value = (checkpoint_header(path) or {}).get("wall_time_s", 0.0)
    return float(value) if isinstance(value, (int, float)) and np.isfinite(value) and value > 0 else 0.0
