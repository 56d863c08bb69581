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


#: OpenMP's wait policy for numba's pool unless the environment sets one: idle threads sleep
#: instead of spinning.  Measured on the shared 2-core machine (docs/relax.md, "Threads"):
#: with libgomp's default spinning, 2 threads under load 2.6–2.8 ran at 0.10–0.52 of one
#: thread (a spinning thread holds the core its partner needs at each of the 3 barriers per
#: step); passive waiting gave the same speed at load 1 and no collapse.
OMP_WAIT_POLICY = "PASSIVE"


@contextmanager
def numba_threads(threads: int):
    """Run numba's parallel kernels on ``threads`` threads inside the block (this thread only), then restore.

    Before numba's pool starts (the first call), ``OMP_WAIT_POLICY`` is set to
    :data:`OMP_WAIT_POLICY` unless the environment already has it (libgomp reads it
    when numba loads it).
    """
    os.environ.setdefault("OMP_WAIT_POLICY", OMP_WAIT_POLICY)
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(old)
