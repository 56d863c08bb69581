"""Rate-limited progress lines on stderr (at most one every ``interval`` seconds), ``prefix: message (t s)``.

The timing and the quiet flag are :class:`hardpack.progress.ProgressPrinter`'s; this adds the
line format of the compare stage (a prefix and the seconds since the start).
"""

from __future__ import annotations

import time

from hardpack.progress import ProgressPrinter


class Progress(ProgressPrinter):
    """Print ``prefix: message (t s)`` to stderr when ``interval`` s have passed since the last line.

    ``enabled=False`` silences it; ``force=True`` in :meth:`say` prints regardless of the interval.
    ``t`` is the wall time since the object was made, s.
    """

    def __init__(self, prefix: str, enabled: bool = True, interval: float = 2.0):
        super().__init__(interval, enabled=enabled)
        self.prefix = prefix

    def say(self, message: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.due(now, force=force):
            self.print(f"{self.prefix}: {message} ({self.elapsed(now):.1f} s)")
