"""``coordinon sweep --status``: what an output folder holds now, for a sweep running elsewhere.

Reads the index (rewritten by the sweep each time a run ends), the lock and the running runs'
checkpoint headers; runs nothing and writes nothing.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from .index import INDEX_NAME, lock_holder, read_index
from .merge import FINISHED
from .plan import expand_runs
from .progress import checkpoint_text, clock
from .runs import checkpoint_path


def sweep_status(config, outdir, now: float | None = None) -> list[str]:
    """Lines describing the sweep's output folder ``outdir``: runs finished, failed and pending,
    whether a sweep is writing there, and each pending run's latest checkpoint (step, φ,
    pressure; how long ago it was written: a sweep writes one every
    ``output.checkpoint_interval`` while the run goes on).

    Raises
    ------
    FileNotFoundError
        ``outdir`` has no index: no sweep has written there.
    """
    from hardpack.checkpoint import checkpoint_header

    outdir = Path(outdir)
    if not (outdir / INDEX_NAME).is_file():
        raise FileNotFoundError(
            f"{outdir}: no {INDEX_NAME}, so no sweep has written there; give the sweep's output folder with -o"
        )
    now = time.time() if now is None else now
    specs = expand_runs(config)
    rows = {r["id"]: r for r in read_index(outdir)}
    status = {s.id: (rows.get(s.id) or {}).get("status", "pending") for s in specs}
    finished = [s for s in specs if status[s.id] in FINISHED]
    failed = [s for s in specs if status[s.id] == "failed"]
    pending = [s for s in specs if status[s.id] not in FINISHED and status[s.id] != "failed"]
    unconverged = sum(status[s.id] == "unconverged" for s in specs)
    holder = lock_holder(outdir)
    lines = [
        f"sweep {config.name}: {outdir}: {len(finished)}/{len(specs)} runs finished ({unconverged} unconverged), "
        f"{len(failed)} failed, {len(pending)} pending; "
        + (f"a sweep is writing to it now ({holder})" if holder else "no sweep is writing to it now")
    ]
    for s in failed:
        error = ((rows.get(s.id) or {}).get("error") or "").splitlines()
        lines.append(f"  {s.id}: failed: {error[0] if error else 'no error recorded'}")
    idle = 0
    for s in pending:
        ck = checkpoint_path(outdir, s)
        header = checkpoint_header(ck)
        try:
            age = now - os.path.getmtime(ck)
        except OSError:  # no checkpoint, or its run ended and removed it since the header was read
            header = None
        if header is None:
            idle += 1
            continue
        lines.append(f"  {s.id}: {checkpoint_text(header)}; checkpoint written {clock(max(age, 0.0))} ago")
    if idle:
        lines.append(f"  {idle} pending run(s) without a checkpoint (not started, or too short to write one)")
    return lines
