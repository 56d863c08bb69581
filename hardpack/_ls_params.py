"""Parameters of the LS generator: defaults, limits, internal constants, and the range checks.

The public names (``DEFAULT_GROWTH_RATE``, ``MAX_GROWTH_RATE``, ``STOP_REASONS``, ``MAX_N``, ``SKIN``)
are re-exported by :mod:`hardpack.generator`.
"""

from __future__ import annotations

import math

from .validate import as_number, check_positive

#: Default growth rate γ = d ln σ / dt.  Chosen from the tables in docs/generator.md: at 0.02
#: (spheropack's default too) equal spheres jam at φ ≈ 0.641 (random close packing) and N=10^4
#: takes ~50 CPU seconds; faster rates give looser packings (0.625 at 0.1), slower ones start to
#: order (0.652 at 0.001).  The contact network of constant-rate growth is hypostatic
#: (Z ≈ 5.6 among non-rattlers); pass ``final_growth_rate=growth_rate/10`` for Z within 0.1 of 6.
DEFAULT_GROWTH_RATE = 0.02

#: Why a run stopped.
STOP_REASONS = {
    "pressure": "the reduced pressure reached stop_pressure (jammed)",
    "target_phi": "the volume fraction reached target_phi",
    "max_collisions": "the collision budget max_collisions was used up",
    "max_time": "the wall-clock budget max_time (seconds) was used up",
    "duration": "the simulated-time budget of a run() call was used up",
    "no_free_volume": "the pressure diverged before the spheres could grow at all "
    "(the start had no free volume, e.g. touching FCC)",
    "self_contact": "a sphere touched its own periodic image (box too small for that sphere)",
}

FCC_PHI = math.pi / math.sqrt(18.0)
MAX_N = (1 << 26) - 1  # packed neighbour entries: index << 5 | image code in an int32
SKIN = 0.25  # shell radius − sphere radius, in mean diameters
WINDOW_GROWTH = 0.01  # largest relative growth of σ in one window
#: Collisions per window: 20 per sphere, at least 2·10^4, at most ``max(10^6, 4 N)``.  The cap
#: of 10^6 (about 2 s) keeps signals, progress lines and checkpoints prompt; above N = 2.5·10^5
#: a window keeps 4 collisions per sphere, so that its O(N) start (0.7 s at N = 10^6: the lists,
#: the calendar and N first predictions) stays a small part of it (docs/generator.md, "Large N").
WINDOW_COLLISIONS_PER_SPHERE = 20
WINDOW_MIN_COLLISIONS = 20_000
WINDOW_MAX_COLLISIONS = 1_000_000
WINDOW_MAX_PER_SPHERE = 4
OVERLAP_TOL = 1e-10  # input overlaps below this (relative to the pair's contact distance) are round-off
#: Largest accepted growth rate γ (also for ``final_growth_rate``).  Above γ ≈ 10 a sphere moves
#: less than 1e-3 of a diameter while σ grows by 1 %: the compression is athermal and φ_J no
#: longer depends on γ (measured at N = 50: φ = 0.631, 0.625, 0.626 at γ = 10, 1e3, 1e10), so
#: faster rates buy nothing; far above (γ² overflows float64 near 1e154) the event times
#: become 0 or NaN and the event loop cannot advance.
MAX_GROWTH_RATE = 100.0
#: Events (collisions, shell escapes, stale predictions) per window allowed per collision of the
#: window's budget, plus per sphere: a window stays bounded even if the collisions stop counting.
#: Normal windows use ≤ 2.1 events per collision (measured: N = 50–1000, γ = 0.002–100).
EVENTS_PER_COLLISION = 16
EVENTS_PER_SPHERE = 1000


# ---------------------------------------------------------------- validation
# Plain numbers go through hardpack.validate.check_positive (``required=True``: a None the
# caller may not give is a missing setting, ValueError); the growth rates add their range.
def _check_growth_rate(name, value, allow_zero=True, allow_none=False):
    """A growth rate: a finite number in [0, MAX_GROWTH_RATE] (``name`` in the message)."""
    if value is None:
        return check_positive(name, value, allow_zero, allow_none=allow_none, required=True)
    v = as_number(name, value)
    if not (0.0 <= v <= MAX_GROWTH_RATE) or (v == 0.0 and not allow_zero):  # NaN fails the first test
        lo = "[0" if allow_zero else "(0"
        raise ValueError(
            f"{name}: {value!r} is outside the allowed range {lo}, {MAX_GROWTH_RATE:g}] (per "
            "reduced time unit); above ~10 the compression is athermal and the packing no longer "
            "depends on the rate, and far above it the event times overflow; give a rate ≤ "
            f"{MAX_GROWTH_RATE:g} (default {DEFAULT_GROWTH_RATE})"
        )
    return v


def _check_count(name, n):
    """The number of spheres must be 2 … MAX_N (field ``name`` in the message)."""
    if n < 2:
        raise ValueError(f"{name}: need at least 2 spheres, got {n}")
    if n > MAX_N:
        raise ValueError(
            f"{name}: at most {MAX_N:,d} spheres (the kernel packs a sphere index and an "
            f"image code into one int32 neighbour entry), got {n:,d}"
        )
