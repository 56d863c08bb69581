"""Rate-limited progress lines on stderr (at most one every ``interval`` seconds)."""

from __future__ import annotations

import sys
import time


class Progress:
    """Print ``prefix: message`` to stderr when ``interval`` s have passed since the last line.

    ``enabled=False`` silences it; ``force=True`` in :meth:`say` prints regardless of the interval.
    """

    def __init__(self, prefix: str, enabled: bool = True, interval: float = 2.0):
        self.prefix = prefix
        self.enabled = enabled
        self.interval = interval
        self._t0 = time.perf_counter()
        self._last = self._t0

    def say(self, message: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if force or now - self._last >= self.interval:
            print(f"{self.prefix}: {message} ({now - self._t0:.1f} s)", file=sys.stderr, flush=True)
            self._last = now
