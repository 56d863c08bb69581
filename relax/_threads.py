"""Threads of the relaxer: how many, and running numba's parallel kernels on them.

``threads=None`` (the default of :func:`relax.run` and ``coordinon relax``) means
every core of the process's affinity (``os.sched_getaffinity``: a job limited by
``taskset``, a batch scheduler or a container's cpuset gets what it was given) for
packings of at least :data:`AUTO_MIN_GRAINS` grains, and one thread below, where a
step is too short for threads to pay (docs/relax.md, "Threads").  The number never
changes the results: the multi-threaded kernel gives the serial kernel's bits.
numba cannot run more threads than its pool (``NUMBA_NUM_THREADS``, the machine's
core count by default; a Dask worker of a sweep has 1); a larger request is capped.
"""

from __future__ import annotations

import numbers
import os
from contextlib import contextmanager

#: Below this many grains ``threads=None`` runs one thread (the measured break-even, docs/relax.md).
AUTO_MIN_GRAINS = 4000


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; ``os.cpu_count()`` where that is unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def numba_pool() -> int:
    """The size of numba's thread pool (``NUMBA_NUM_THREADS``), without starting it."""
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def resolve_threads(threads, n: int) -> int:
    """The number of threads a run of ``n`` grains uses.

    Parameters
    ----------
    threads : int or None
        An integer ≥ 1, or None for the default (all cores of the affinity from
        :data:`AUTO_MIN_GRAINS` grains on, else 1).
    n : int
        Number of grains.

    Returns
    -------
    int
        ``threads`` (or the default) capped at numba's pool and at ``n``.

    Raises
    ------
    ValueError
        If ``threads`` is not None or an integer ≥ 1.
    """
    if threads is None:
        want = available_cores() if n >= AUTO_MIN_GRAINS else 1
    elif isinstance(threads, bool) or not isinstance(threads, numbers.Integral) or threads < 1:
        raise ValueError(f"threads: expected an integer >= 1 or None (all cores), got {threads!r}")
    else:
        want = int(threads)
    return max(1, min(want, numba_pool(), max(1, int(n))))


#: libgomp's spin count for numba's pool unless the environment sets ``OMP_WAIT_POLICY`` or
#: ``GOMP_SPINCOUNT``: a thread waiting at a barrier spins this many times (≈ 12 ns each here, so
#: ≈ 0.13 ms), then sleeps.  Measured on the 2-core machine (docs/relax.md, "Threads"): a
#: sleeping thread costs ≈ 90 µs to wake per parallel region (3 regions a step), which at
#: N = 10⁴ (≈ 1.4 ms a step) cut 2 threads to 1.02–1.21× of one under ``PASSIVE`` against
#: 1.47–1.59× with this spin; libgomp's default spin (≈ 4 ms) starved a partner thread whenever
#: another job held a core.  On a loaded machine 2 threads lose against 1 under any policy, and
#: ``threads=None`` then runs one (:class:`ThreadTuner`).
GOMP_SPINCOUNT = "10000"


@contextmanager
def numba_threads(threads: int):
    """Run numba's parallel kernels on ``threads`` threads inside the block (this thread only), then restore.

    Before numba's pool starts (the first call), ``GOMP_SPINCOUNT`` is set to
    :data:`GOMP_SPINCOUNT` unless the environment has ``OMP_WAIT_POLICY`` or
    ``GOMP_SPINCOUNT`` (libgomp reads them when numba loads it).
    """
    if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
        os.environ["GOMP_SPINCOUNT"] = GOMP_SPINCOUNT
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(old)


class ThreadTuner:
    """Chooses, chunk by chunk, between one thread and ``threads`` from the measured speed.

    ``threads=None`` runs with a tuner: a second core is not always free (a shared machine,
    another job, a sweep beside the run), and two threads whose partner is held lose against
    one (0.6–0.9× at N = 10⁴ with another job on one of 2 cores, docs/relax.md, "Threads").
    The thread count never changes the results (the kernels give the same bits), so wall
    time may choose it: the tuner times every call, keeps a running mean of the seconds per
    step on each count, runs the faster one and re-tries the other every
    :attr:`probe_every`-th call, so a machine that frees up (or fills) is followed.

    The first call on each count is not timed (it may compile or load the kernel), nor is
    a call of fewer than :attr:`min_steps` steps.

    Parameters
    ----------
    threads : int
        The most threads (≥ 2).
    probe_every : int
        Every this many calls, the other count runs once.
    margin : float
        Switch only when the other count's mean is below ``margin`` × this one's (hysteresis
        against the machine's ±15 % noise).

    Examples
    --------
    Calls of 100 steps: the first on each count is not timed; one thread is then faster.

    >>> t = ThreadTuner(2)
    >>> for seconds in (9.0, 1.0, 1.0, 0.6):
    ...     n = t.choose()
    ...     t.report(n, seconds, 100)
    >>> t.current, t.steps
    (1, {1: 200, 2: 200})
    """

    min_steps = 20

    def __init__(self, threads: int, probe_every: int = 16, margin: float = 0.9):
        if threads < 2:
            raise ValueError(f"ThreadTuner: threads must be >= 2, got {threads}")
        self.threads = int(threads)
        self.probe_every = int(probe_every)
        self.margin = float(margin)
        self.current = self.threads
        self.mean: dict[int, float] = {}
        self.calls = 0
        self.steps = {1: 0, self.threads: 0}
        self._seen: set[int] = set()

    def other(self) -> int:
        return 1 if self.current != 1 else self.threads

    def choose(self) -> int:
        """Threads for the next call: the current count, or the other one to (re-)time it."""
        self.calls += 1
        if self.current in self.mean and (self.other() not in self.mean or self.calls % self.probe_every == 0):
            return self.other()
        return self.current

    def report(self, threads: int, seconds: float, steps: int) -> None:
        """Record a call of ``steps`` steps on ``threads`` that took ``seconds`` of wall time."""
        self.steps[threads] += int(steps)
        if threads not in self._seen:
            self._seen.add(threads)
            return
        if steps < self.min_steps:
            return
        t = seconds / steps
        old = self.mean.get(threads)
        self.mean[threads] = t if old is None else 0.5 * (old + t)
        o = self.other()
        if o in self.mean and self.current in self.mean and self.mean[o] < self.margin * self.mean[self.current]:
            self.current = o
