"""Threads of the analysis: numba's parallel kernels and freud (TBB), set for one call.

``threads=None`` means every core of the process's affinity (``os.sched_getaffinity``, so a
job limited by ``taskset``, a batch scheduler or a container's cpuset gets what it was given).
Results do not depend on the number: the parallel kernels split work into fixed pieces and
each piece's arithmetic is that of the serial code (docs/analysis.md, Performance).
"""

from __future__ import annotations

import functools
import os
from contextlib import contextmanager


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; ``os.cpu_count()`` where that is unknown)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def resolve_threads(threads) -> int:
    """``threads`` validated: an integer ≥ 1, or None for :func:`available_cores`."""
    if threads is None:
        return available_cores()
    if isinstance(threads, bool) or int(threads) != threads or threads < 1:
        raise ValueError(f"threads: expected an integer >= 1 or None (all cores), got {threads!r}")
    return int(threads)


@contextmanager
def threads_used(threads: int):
    """Run numba's parallel kernels and freud on ``threads`` threads inside the block, then restore.

    numba cannot exceed the pool it started with (``NUMBA_NUM_THREADS``, the machine's core
    count by default); a larger request is capped there.
    """
    import freud.parallel
    import numba

    old_numba = numba.get_num_threads()
    old_freud = freud.parallel.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    freud.parallel.set_num_threads(int(threads))
    try:
        yield
    finally:
        numba.set_num_threads(old_numba)
        freud.parallel.set_num_threads(old_freud or None)


def threaded(fn):
    """Decorator: the keyword ``threads`` of ``fn`` is validated first, then ``fn`` runs under it."""

    @functools.wraps(fn)
    def run(*args, threads=None, **kwargs):
        n = resolve_threads(threads)
        with threads_used(n):
            return fn(*args, threads=n, **kwargs)

    return run
