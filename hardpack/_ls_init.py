"""The LS starting state (:func:`init`) and the overlap measures it and the final packing use.

:func:`init` draws the relative diameters, places the spheres by random
sequential addition (or takes given positions, checked for overlaps) and draws
Maxwell velocities at kT = 1; internal units have mean diameter 1.
"""

from __future__ import annotations

import math

import numpy as np

from ._ls_params import OVERLAP_TOL, _check_count
from ._ls_state import LSState
from .box import as_box
from .validate import check_positive


def _images_pairs(pos, radii, box, max_gap_abs):
    """All (i, j, gap) with gap ≤ max_gap_abs over every periodic image (small boxes; O(N²))."""
    n = pos.shape[0]
    rmax = radii.max()
    k = np.ceil((2 * rmax + max(max_gap_abs, 0)) / box).astype(int)
    shifts = np.array(np.meshgrid(*[np.arange(-kk, kk + 1) for kk in k], indexing="ij")).reshape(3, -1).T
    out = []
    for i in range(n):
        d = pos[None, i:, :] - pos[i][None, None, :]  # (1, n-i, 3)
        d = d + (shifts * box)[:, None, :]  # (S, n-i, 3)
        dist = np.sqrt(np.einsum("sjk,sjk->sj", d, d))
        gap = dist - (radii[i] + radii[i:])[None, :]
        self_zero = np.all(shifts == 0, axis=1)
        gap[self_zero, 0] = np.inf
        jj = np.nonzero(gap <= max_gap_abs)
        for s_idx, jrel in zip(*jj, strict=True):
            out.append((i, i + jrel, gap[s_idx, jrel]))
    return out


def _min_relative_gap(pos, radii, box):
    """Smallest (r − S)/S over all pairs (and images); +inf if no pair is within reach."""
    from .neighbors import near_pairs

    try:
        _, _, gap, _ = near_pairs(pos, radii, box, 0.0, relative=True)
        return float(gap.min()) if gap.size else math.inf
    except ValueError:
        pairs = _images_pairs(pos, radii, box, 2 * radii.max())
        best = math.inf
        for i, j, g in pairs:
            best = min(best, g / (radii[i] + radii[j]))
        return best


def max_overlap(positions, radii, box) -> float:
    """Largest overlap ``(R_i + R_j) − r_ij`` over all pairs, divided by the mean diameter (≥ 0)."""
    g = _min_relative_gap(np.asarray(positions, float), np.asarray(radii, float), as_box(box))
    if not math.isfinite(g) or g >= 0:
        return 0.0
    # relative gap × contact distance / mean diameter; bound with the largest contact distance
    from .neighbors import near_pairs

    pos = np.asarray(positions, float)
    r = np.asarray(radii, float)
    b = as_box(box)
    try:
        _, _, gap, _ = near_pairs(pos, r, b, 0.0, relative=False)
        worst = -float(gap.min())
    except ValueError:
        worst = -min(gg for _, _, gg in _images_pairs(pos, r, b, 0.0))
    return max(worst, 0.0) / (2.0 * float(r.mean()))


def _make_diameters(n, radii, polydispersity, size_ratio, rng):
    """Relative diameters a_i with mean 1 (and the absolute scale if radii were given)."""
    if radii is not None:
        r = np.asarray(radii, dtype=np.float64)
        if r.ndim == 0:
            if n is None:
                raise ValueError("radii: a scalar radius needs n")
            r = np.full(int(n), float(r))
        if r.ndim != 1:
            raise ValueError(f"radii: expected shape (N,), got {r.shape}")
        if n is not None and r.shape[0] != int(n):
            raise ValueError(f"radii: has {r.shape[0]} entries but n={n}; pass one of them or make them agree")
        if not np.all(np.isfinite(r)):
            bad = int(np.flatnonzero(~np.isfinite(r))[0])
            raise ValueError(f"radii: particle {bad} has radius {r[bad]!r}; radii must be finite numbers")
        if np.any(r <= 0):
            bad = int(np.flatnonzero(r <= 0)[0])
            raise ValueError(f"radii: particle {bad} has radius {r[bad]!r}; radii must be > 0")
        if polydispersity or size_ratio is not None:
            raise ValueError("radii: give either radii or polydispersity/size_ratio, not both")
        return r * 2.0 / (2.0 * r.mean()), 2.0 * float(r.mean())
    if n is None:
        raise ValueError("n: give the number of spheres (n ≥ 2) or a radii array")
    if isinstance(n, bool) or int(n) != n:
        raise TypeError(f"n: expected an integer, got {n!r}")
    n = int(n)
    _check_count("n", n)
    if size_ratio is not None:
        sr = check_positive("size_ratio", size_ratio)
        if sr < 1:
            raise ValueError(f"size_ratio: the large/small diameter ratio must be ≥ 1, got {size_ratio!r}")
        if polydispersity:
            raise ValueError("size_ratio: give either size_ratio (binary 50:50 mixture) or polydispersity")
        d = np.ones(n)
        d[: n // 2] = sr
        rng.shuffle(d)
    elif polydispersity:
        pd = check_positive("polydispersity", polydispersity, allow_zero=True)
        if pd >= 1:
            raise ValueError(f"polydispersity: std/mean of the diameters must be < 1, got {polydispersity!r}")
        # log-normal diameters with mean 1 and std pd (always positive)
        s2 = math.log1p(pd * pd)
        d = rng.lognormal(-0.5 * s2, math.sqrt(s2), n)
    else:
        d = np.ones(n)
    return d / d.mean(), None


def init(
    n=None, *, radii=None, positions=None, box=None, polydispersity=0.0, size_ratio=None, seed=0, phi_init=0.3
) -> LSState:
    """Build the starting state: sizes, non-overlapping positions and Maxwell velocities at kT = 1.

    Parameters
    ----------
    n : int, optional
        Number of spheres (≥ 2).  Not needed when ``radii`` is an array.
    radii : array_like (N,) or float, optional
        Sphere radii.  With ``positions`` and ``box`` they are absolute (the
        start is exactly that configuration); otherwise only their ratios
        matter and the box is sized for ``phi_init``.
    positions : array_like (N, 3), optional
        Starting centres (needs ``radii`` and ``box``).  Must not overlap.
    box : float or (3,), optional
        Box lengths.  Without ``positions``: the box shape (scaled to reach
        ``phi_init``); default a cube.
    polydispersity : float
        Standard deviation / mean of log-normal diameters (0 = monodisperse).
    size_ratio : float, optional
        Binary 50:50 mixture of diameters 1 : ``size_ratio``.
    seed : int
        Seed for sizes, positions (random sequential addition) and velocities.
    phi_init : float
        Starting volume fraction when positions are generated (≤ 0.35).

    Raises
    ------
    ValueError
        Before any work, for NaN or non-positive radii, NaN positions,
        overlapping input, n < 2, or an unreachable ``phi_init``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise TypeError(f"seed: expected a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    a, dscale = _make_diameters(n, radii, polydispersity, size_ratio, rng)
    n = a.shape[0]
    _check_count("radii", n)
    if positions is not None:
        if radii is None or box is None:
            raise ValueError("positions: a given start needs radii and box as well")
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (n, 3):
            raise ValueError(f"positions: expected shape ({n}, 3), got {pos.shape}")
        if not np.all(np.isfinite(pos)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(pos), axis=1))[0])
            raise ValueError(
                f"positions: particle {bad} has a non-finite coordinate {pos[bad].tolist()}; fix or remove it"
            )
        L = as_box(box)
        r_abs = np.asarray(radii, dtype=np.float64) * np.ones(n)
        if 2 * r_abs.max() >= L.min():
            raise ValueError(
                f"box: the largest sphere (diameter {2 * r_abs.max():.4g}) does not fit in the "
                f"smallest box length {L.min():.4g} without touching its own image"
            )
        pos = np.mod(pos, L)
        pos[pos >= L] = 0.0
        gmin = _min_relative_gap(pos, r_abs, L)
        if gmin < -OVERLAP_TOL:
            raise ValueError(
                f"positions: spheres overlap (smallest gap {gmin:.3e} of a contact distance); "
                "give non-overlapping spheres (touching is allowed)"
            )
        # internal units: mean diameter 1
        pos = pos / dscale
        L = L / dscale
        phi0 = float(np.pi / 6 * np.sum(a**3) / np.prod(L))
        phi_init_used = phi0
    else:
        pi = check_positive("phi_init", phi_init, required=True)
        if pi > 0.35:
            raise ValueError(
                f"phi_init: random sequential addition cannot reach {phi_init!r} reliably; "
                "use phi_init ≤ 0.35 (the generator compresses from there)"
            )
        shape = np.ones(3) if box is None else as_box(box) / as_box(box).max()
        vol = np.pi / 6 * np.sum(a**3) / pi
        L = shape * (vol / np.prod(shape)) ** (1.0 / 3.0)
        if a.max() >= L.min():
            raise ValueError(
                f"phi_init: at {pi} the largest sphere does not fit in the box without touching "
                f"its own image; use more spheres, a smaller size ratio, or a lower phi_init"
            )
        from ._ls_place import rsa_place

        pos, placed = rsa_place(0.5 * a, L, int(seed) % (2**31), 200000)
        if placed < n:
            raise ValueError(
                f"phi_init: random insertion placed only {placed} of {n} spheres at φ={pi}; use a lower phi_init"
            )
        phi_init_used = pi
    vel = rng.standard_normal((n, 3))
    vel -= vel.mean(axis=0)
    vel *= math.sqrt(3 * n / max(np.sum(vel * vel), 1e-300))
    params = dict(
        seed=int(seed),
        polydispersity=float(polydispersity or 0.0),
        size_ratio=None if size_ratio is None else float(size_ratio),
        phi_init=float(phi_init_used),
    )
    return LSState(
        positions=pos, velocities=vel, diameters=a, box=np.asarray(L, float), sigma=1.0, params=params, sigma_start=1.0
    )
