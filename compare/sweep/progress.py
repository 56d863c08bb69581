"""Progress of a whole sweep: status lines, events and the ETA."""

from __future__ import annotations

import math
import sys
import time


def clock(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class SweepProgress:
    """Whole-sweep progress lines on a stream, at most one every ``interval`` s (events always)."""

    def __init__(self, name: str, total: int, enabled: bool, stream=None, interval: float = 2.0):
        self.name, self.total, self.enabled = name, total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def event(self, text: str) -> None:
        if self.enabled:
            print(f"sweep {self.name}: {text}", file=self.stream, flush=True)

    def status(
        self,
        done: int,
        reused: int,
        running: int,
        failed: int,
        workers: int | None,
        eta: float | None,
        force: bool = False,
    ) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < self.interval):
            return
        self.last = now
        waiting = self.total - done - running - failed
        wk = f", {workers} workers" if workers is not None else ""
        print(
            f"sweep {self.name}: {done}/{self.total} done ({reused} reused), {running} running, "
            f"{failed} failed, {max(waiting, 0)} waiting{wk}; elapsed {clock(now - self.t0)}, "
            f"ETA {clock(eta)}",
            file=self.stream,
            flush=True,
        )


def eta(rows_by_id, waiting_specs, running: list, workers: int) -> float | None:
    """Remaining wall time, s.

    Per kind (ls/rcp/rlp) the mean wall time of the finished runs (reused ones
    included: their files record it); each waiting run costs that mean, each running one the mean less
    the time it has run already (not below 0); the sum is shared by the workers.
    ``running`` lists (spec, elapsed seconds) of the running runs.
    """
    walls: dict[str, list] = {}
    for row in rows_by_id.values():
        if row["status"] in ("done", "unconverged") and row["wall_s"]:
            walls.setdefault(row["kind"], []).append(row["wall_s"])
    if not walls:
        return None
    overall = sum(sum(v) for v in walls.values()) / sum(len(v) for v in walls.values())

    def mean(spec):
        w = walls.get(spec.kind)
        return (sum(w) / len(w)) if w else overall

    total = sum(mean(s) for s in waiting_specs)
    total += sum(max(mean(s) - elapsed, 0.0) for s, elapsed in running)
    return total / max(workers, 1)
