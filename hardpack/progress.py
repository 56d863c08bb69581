"""Progress lines on stderr, throttled by the wall clock: the part that every stage shares.

The LS run loop (:mod:`hardpack._ls_run`), the relax driver (:mod:`relax.driver`) and the
analyses of :mod:`compare` each say *what* a line holds; :class:`ProgressPrinter` says *when*
one is due (at most one every ``interval`` seconds of wall clock) and prints it to stderr unless
silenced.  The wall clock decides only whether a line is printed, never what is computed: a
caller asks :meth:`ProgressPrinter.due` at points of its own choosing (an LS window, a relax
chunk boundary, a step of an analysis), and its results are the same with or without lines.
"""

from __future__ import annotations

import sys
import time


def say(message: str, enabled: bool = True) -> None:
    """Print ``message`` as one line on stderr (flushed at once), unless ``enabled`` is False."""
    if enabled:
        print(message, file=sys.stderr, flush=True)


class ProgressPrinter:
    """At most one progress line every ``interval`` seconds of wall clock, on stderr.

    Parameters
    ----------
    interval : float
        Seconds of wall clock (:func:`time.perf_counter`) from one line to the next; 0 lets
        every :meth:`due` through.
    enabled : bool
        False silences :meth:`print` (the quiet flag, ``-q``).  :meth:`due` keeps time either
        way, so a caller that builds its line only when one is due does the same work quiet
        or not.
    start : float, optional
        The :func:`time.perf_counter` reading the first interval counts from (default: now).

    Attributes
    ----------
    t0 : float
        ``start``: :meth:`elapsed` counts from it (s, :func:`time.perf_counter`).
    last : float
        When the last line was due (``t0`` before the first), s.
    """

    def __init__(self, interval: float = 2.0, *, enabled: bool = True, start: float | None = None):
        self.interval = interval
        self.enabled = bool(enabled)
        self.t0 = time.perf_counter() if start is None else start
        self.last = self.t0

    def due(self, now: float | None = None, *, force: bool = False) -> bool:
        """Whether a line is due at ``now`` (default: the clock now); if so, the next interval starts.

        Parameters
        ----------
        now : float, optional
            A :func:`time.perf_counter` reading, s (the caller's own, to share one reading
            with its other clock decisions).
        force : bool
            Due regardless of the interval (a closing line).
        """
        if now is None:
            now = time.perf_counter()
        if force or now - self.last >= self.interval:
            self.last = now
            return True
        return False

    def elapsed(self, now: float | None = None) -> float:
        """Seconds of wall clock from ``t0`` to ``now`` (default: the clock now)."""
        return (time.perf_counter() if now is None else now) - self.t0

    def print(self, message: str) -> None:
        """Print ``message`` to stderr, unless silenced (``enabled`` False)."""
        say(message, self.enabled)
