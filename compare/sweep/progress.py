"""Progress of a whole sweep: status lines, events and the ETA."""

from __future__ import annotations

import heapq
import math
import statistics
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
    """Whole-sweep progress lines on a stream, at most one every ``interval`` s (events always),
    and one line per running run every ``run_interval`` s (:func:`run_line`)."""

    def __init__(
        self, name: str, total: int, enabled: bool, stream=None, interval: float = 2.0, run_interval: float = 60.0
    ):
        self.name, self.total, self.enabled = name, total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval, self.run_interval = interval, run_interval
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.last_runs = self.t0  # the first run lines come one run_interval after the start

    def runs_due(self) -> bool:
        """Whether the running runs' lines are due now (if so, the next interval starts)."""
        now = time.perf_counter()
        if not self.enabled or now - self.last_runs < self.run_interval:
            return False
        self.last_runs = now
        return True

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


def pressure_text(p: float) -> str:
    """A pressure in Pa as a reader wants it: 4 significant digits in Pa, kPa or MPa
    (``9998 Pa``, ``10 kPa``, ``1.002 MPa``)."""
    for scale, unit in ((1e6, "MPa"), (1e3, "kPa")):
        if abs(p) >= scale:
            return f"{p / scale:.4g} {unit}"
    return f"{p:.4g} Pa"


def checkpoint_text(header: dict | None) -> str:
    """Where a run is, from its latest checkpoint's header
    (:func:`hardpack.checkpoint.checkpoint_header`): a relaxation's step, φ, pressure and
    compression stage, an LS run's collisions, and how far into the run it was written."""
    if not header:
        return "no checkpoint yet"
    parts = []
    if isinstance(header.get("steps"), int):
        parts.append(f"step {header['steps']:,}".replace(",", " "))
    if isinstance(header.get("collisions"), int):
        parts.append(f"{header['collisions']:,} collisions".replace(",", " "))
    if isinstance(header.get("phi"), float):
        parts.append(f"phi {header['phi']:.5f}")
    if isinstance(header.get("pressure_pa"), float):
        parts.append(f"P {pressure_text(header['pressure_pa'])}")
    compression = header.get("compression")
    if isinstance(compression, dict) and compression.get("stage"):
        parts.append(str(compression["stage"]))
    wall = header.get("wall_time_s")
    if isinstance(wall, (int, float)) and math.isfinite(wall):
        parts.append(f"as of {clock(wall)} into the run")
    return ", ".join(parts)


def run_line(run_id: str, elapsed_s: float, header: dict | None) -> str:
    """One running run's line: how long it has run (its checkpoint's time included) and where it
    is (:func:`checkpoint_text`)."""
    return f"{run_id} running {clock(elapsed_s)}, {checkpoint_text(header)}"


def _mu_rank(mu) -> float | None:
    """A run's μ on one axis for "nearest μ": log10(μ + 10⁻⁴), with ∞ at 10³ (above any finite
    μ); None for LS runs."""
    if mu is None:
        return None
    mu = float(mu)  # the index writes ∞ as "inf"
    return 1e3 if math.isinf(mu) else math.log10(mu + 1e-4)


def eta(rows_by_id, waiting_specs, running: list, workers: int, prior: dict | None = None) -> float | None:
    """Remaining wall time, s.

    With ``prior`` (run id -> expected wall time in s, or None: an earlier sweep's costs,
    :func:`compare.sweep.schedule.run_costs` of ``--costs``) a run that has one is expected to cost
    it times this machine's speed against that sweep: the geometric median (exp of the median log)
    of wall time / prior over the finished runs that have a prior, 1 while there are none.  Any
    other run is expected to cost the mean wall time of the finished runs (reused ones included:
    their files record it) most like it: the same kind, N and μ (other seeds) if there are any;
    else the same kind and N at the nearest μ (an RLP run's cost depends strongly, and not
    monotonically, on μ, so the mean over all μ would mislead); else the same kind; else all
    finished runs.  A running run has its estimate left less the time it has run already (not
    below 0), the elapsed time including what a resumed run's checkpoint had run; ``running`` lists
    (spec, elapsed seconds).  The ETA is when the last run ends if each of the ``workers`` ends its
    running run and then takes the next of ``waiting_specs`` (in their order) whenever it is free:
    about the sum over the workers while many runs wait, and the longest remainder at a sweep's
    tail, where the sum / workers would promise the end too early.  Dependencies are not modelled.
    None while no run has finished and some run has no prior, and while the only runs left are
    running past their estimates.
    """
    prior = prior or {}
    finished = [
        (run_id, row)
        for run_id, row in rows_by_id.items()
        if row["status"] in ("done", "unconverged") and row["wall_s"]
    ]
    done = [(row["kind"], row.get("n"), _mu_rank(row.get("mu")), float(row["wall_s"])) for _, row in finished]
    logs = [math.log(float(row["wall_s"]) / prior[i]) for i, row in finished if prior.get(i)]
    speed = math.exp(statistics.median(logs)) if logs else 1.0

    def mean(xs):
        return sum(xs) / len(xs)

    def estimate(spec):
        known = prior.get(getattr(spec, "id", None))
        if known:
            return known * speed
        if not done:
            return None
        rank = _mu_rank(spec.mu)
        same = [d for d in done if d[0] == spec.kind and d[1] == spec.n]
        if same and rank is not None:  # a relaxation: one kind is all LS or all relaxations
            gap = min(abs(d[2] - rank) for d in same)
            return mean([d[3] for d in same if abs(d[2] - rank) == gap])
        if same:
            return mean([d[3] for d in same])
        kind = [d[3] for d in done if d[0] == spec.kind]
        return mean(kind) if kind else mean([d[3] for d in done])

    waiting = [estimate(s) for s in waiting_specs]
    ongoing = [(estimate(s), elapsed) for s, elapsed in running]
    if None in waiting or any(e is None for e, _ in ongoing):
        return None
    # each worker first ends its running run, then takes the next waiting run whenever it is free
    free = [max(e - elapsed, 0.0) for e, elapsed in ongoing]
    free += [0.0] * max(max(workers, 1) - len(free), 0)
    heapq.heapify(free)
    for e in waiting:
        heapq.heappush(free, heapq.heappop(free) + e)
    end = max(free)
    # every run left has outlasted its estimate: its end is not known, and 0:00 would be wrong
    return None if end == 0.0 and ongoing else end
