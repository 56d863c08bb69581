"""The output folder of a sweep: file layout, index rows, file states and resume.

``<output>/index.jsonl`` holds one row per run (columns :data:`INDEX_COLUMNS`);
only the client rewrites it, atomically.  A run is *finished* when its file
``packings/<id>.h5`` reads with :func:`hardpack.read` and its provenance carries
``sweep_status = "done"`` and the run's ``sweep_key``; the rows of finished runs
are rebuilt from their files (:func:`inspect_run`, :func:`prepare_rows`), so the
index never has to be trusted on ``--resume``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
from pathlib import Path
from typing import Any

from .config import mu_label
from .plan import RunSpec

INDEX_NAME = "index.jsonl"
SUMMARY_NAME = "sweep.json"
PACKINGS_DIR = "packings"
LOCK_NAME = ".sweep.lock"

#: Columns of every index row (``analysis`` holds the compare.analyze row).
INDEX_COLUMNS = (
    "id",
    "kind",
    "protocol",
    "n",
    "seed",
    "mu",
    "mu_value",
    "status",
    "path",
    "depends_on",
    "key",
    "converged",
    "wall_s",
    "started",
    "finished",
    "worker",
    "attempts",
    "resumed",
    "error",
    "traceback",
    "analysis",
)


def json_clean(value):
    """JSON-able scalars only: numpy scalars unwrapped, NaN/inf → None, arrays dropped."""
    import numpy as np

    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            c = json_clean(v)
            if c is not _DROP:
                out[str(k)] = c
        return out
    if isinstance(value, (list, tuple)):
        items = [json_clean(v) for v in value]
        return [v for v in items if v is not _DROP]
    if isinstance(value, np.ndarray):
        return _DROP
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Path):
        return str(value)
    return str(value)


_DROP = object()


# ------------------------------------------------------------ file states
def run_path(outdir, spec: RunSpec) -> Path:
    """``<outdir>/packings/<id>.h5``."""
    return Path(outdir) / PACKINGS_DIR / f"{spec.id}.h5"


def mu_json(mu):
    if mu is None:
        return None
    return mu_label(mu) if math.isinf(mu) else float(mu)


def pending_row(spec: RunSpec, outdir) -> dict:
    return {
        "id": spec.id,
        "kind": spec.kind,
        "protocol": spec.protocol,
        "n": spec.n,
        "seed": spec.seed,
        "mu": mu_json(spec.mu),
        "mu_value": spec.mu_value,
        "status": "pending",
        "path": str(run_path(outdir, spec).relative_to(outdir)),
        "depends_on": list(spec.depends),
        "key": spec.key,
        "converged": None,
        "wall_s": None,
        "started": None,
        "finished": None,
        "worker": None,
        "attempts": 0,
        "resumed": False,
        "error": None,
        "traceback": None,
        "analysis": None,
    }


def run_wall_s(info: dict) -> float | None:
    """A finished run's wall time in seconds, every invocation together.

    ``sweep_wall_s`` (its making and analysis) counts, since 2026-12-22, the time its checkpoint
    had already run (``sweep_resumed_wall_s``).  A file written before counts only the last
    invocation; the runner's own total ``wall_time_s`` (LS and relax keep it across a resume) is
    then the larger, and is taken, without the analysis' few seconds (not for an LS file copied
    from ``[generator] packing``, whose ``wall_time_s`` is that of the code that made it).
    """
    wall = info.get("sweep_wall_s")
    total = info.get("wall_time_s")
    if wall is None or not isinstance(total, (int, float)) or "sweep_copied_from" in info:
        return wall
    return max(float(wall), float(total))


def row_from_info(spec: RunSpec, info: dict, outdir) -> dict:
    row = pending_row(spec, outdir)
    converged = info.get("converged")
    if converged is not None:
        converged = bool(converged)
    row.update(
        converged=converged,
        wall_s=run_wall_s(info),
        started=info.get("sweep_started"),
        finished=info.get("sweep_finished"),
        worker=info.get("sweep_worker"),
        analysis=json_clean(info.get("sweep_analysis") or {}),
    )
    row["status"] = "unconverged" if (converged is False and spec.kind != "ls") else "done"
    return row


def inspect_run(path, spec: RunSpec) -> tuple[str, Any]:
    """State of a run's output file.

    Returns
    -------
    ("missing", None)
        No file.
    ("done", info)
        A complete file of this run (``sweep_status == "done"``, same ``sweep_key``).
    ("broken", reason)
        A file that does not read, or is not marked finished: it will be redone.
    ("other", key)
        A complete file made with other settings (another ``sweep_key``).
    """
    import hardpack

    path = Path(path)
    if not path.exists():
        return "missing", None
    try:
        packing = hardpack.read(path)
    except Exception as exc:  # any unreadable file is redone, whatever the reason
        return "broken", f"{type(exc).__name__}: {exc}"
    info = packing.info
    if info.get("sweep_status") != "done" or info.get("sweep_id") != spec.id:
        return "broken", "not marked finished by the sweep (sweep_status != 'done')"
    if info.get("sweep_key") != spec.key:
        return "other", info.get("sweep_key")
    return "done", info


def prepare_rows(outdir: Path, specs: list, resume: bool, event) -> dict:
    """The index rows at the start of a sweep: finished runs from their files, the rest pending.

    Refuses an output folder that holds run files without ``resume``, and finished
    files made with other settings; removes the temporary files of workers killed
    mid-write (``.*.part``).  ``event(text)`` reports each broken file that will be redone.

    Returns
    -------
    dict
        run id -> index row (``resumed = True`` for the finished runs).

    Raises
    ------
    FileExistsError
        Run files are present and ``resume`` is False.
    ValueError
        A finished file was made with other settings (another ``sweep_key``).
    """
    states = {s.id: inspect_run(run_path(outdir, s), s) for s in specs}
    present = [sid for sid, (st, _) in states.items() if st != "missing"]
    if present and not resume:
        raise FileExistsError(
            f"{outdir} already holds {len(present)} run file(s) of a sweep (e.g. {present[0]}); pass "
            "--resume (resume=True) to skip finished runs and redo broken ones, or choose another "
            "output folder with -o"
        )
    other = [sid for sid, (st, _) in states.items() if st == "other"]
    if other:
        raise ValueError(
            f"{outdir}: {len(other)} finished run(s) were made with other settings than this sweep file "
            f"(e.g. {other[0]}: generator settings or packing file, scene, relax or analysis options, "
            "or runner differ); "
            "use a new output folder with -o, or delete those files to redo them"
        )
    for stale in (outdir / PACKINGS_DIR).glob(".*.part"):  # temp files of workers killed mid-write
        with contextlib.suppress(OSError):
            stale.unlink()

    rows: dict[str, dict] = {}
    for s in specs:
        st, info = states[s.id]
        if st == "done":
            rows[s.id] = row_from_info(s, info, outdir)
            rows[s.id]["resumed"] = True
        else:
            rows[s.id] = pending_row(s, outdir)
            if st == "broken":
                event(f"redoing {s.id}: its file is broken ({info})")
    return rows


def write_index(outdir, rows) -> Path:
    """Rewrite ``<outdir>/index.jsonl`` atomically (one JSON object per run)."""
    from hardpack.atomic import atomic_path  # hardpack loads numpy and scipy: only when writing

    path = Path(outdir) / INDEX_NAME
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            for row in rows:
                fh.write(json.dumps(json_clean(row), allow_nan=False) + "\n")
    return path


def read_index(outdir) -> list[dict]:
    """The rows of ``<outdir>/index.jsonl``."""
    path = Path(outdir) / INDEX_NAME
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def write_json(path, data) -> None:
    """Write ``data`` as indented JSON, atomically (the summary ``sweep.json``)."""
    from hardpack.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(json_clean(data), fh, indent=2)
            fh.write("\n")


@contextlib.contextmanager
def output_lock(outdir: Path):
    """Hold ``<outdir>/.sweep.lock`` (an exclusive ``flock``) while a sweep writes there.

    Raises FileExistsError at once if another sweep holds it; the file keeps ``host:pid``.
    """
    import fcntl

    path = outdir / LOCK_NAME
    fh = open(path, "a+")
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise FileExistsError(
                f"another sweep is writing to {outdir} (lock {path}); "
                "wait for it to finish or choose another output folder with -o"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{socket.gethostname()}:{os.getpid()}\n")
        fh.flush()
        yield
    finally:
        with contextlib.suppress(OSError):
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def lock_holder(outdir) -> str | None:
    """``host:pid`` of the sweep writing to ``outdir`` now (it holds ``.sweep.lock``), else None.

    Probes the lock with a shared ``flock`` held for a moment: a sweep that starts in that
    moment is refused as if another were running, and says so."""
    import fcntl

    path = Path(outdir) / LOCK_NAME
    if not path.is_file():
        return None
    with open(path) as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return fh.read().strip() or "another process"
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
    return None
