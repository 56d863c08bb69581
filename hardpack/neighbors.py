"""Near-contact pairs in a periodic box (k-d tree, scipy).

Used wherever contacts are counted from geometry: the generator's jamming
checks, rattler detection and the analysis stage.  Gaps are surface-to-surface
distances ``h_ij = r_ij - (R_i + R_j)``; a *relative* gap divides by the
contact distance ``R_i + R_j`` (one diameter for equal spheres), matching the
paper's Δr = (r − R)/(2R) of Eq. (dgz).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .box import minimum_image


def near_pairs(positions: np.ndarray, radii: np.ndarray, box: np.ndarray, max_gap: float, relative: bool = True):
    """All pairs whose gap is at most ``max_gap``.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        Centres, wrapped into ``[0, L)``.
    radii : ndarray, shape (N,)
    box : ndarray, shape (3,)
    max_gap : float
        Largest gap kept.  With ``relative=True`` it is in units of the pair's
        contact distance ``R_i + R_j``; otherwise in length units.  Negative
        values select overlapping pairs only.
    relative : bool

    Returns
    -------
    i, j : ndarray of int64, shape (M,)
        Pair indices with ``i < j``.
    gap : ndarray of float64, shape (M,)
        The gap of each pair, in the same units as ``max_gap``.
    rij : ndarray of float64, shape (M, 3)
        Minimum-image vectors from i to j.

    Notes
    -----
    Requires every box length to exceed twice the search radius (otherwise a
    pair could touch through two images); a ValueError says so.
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    box = np.asarray(box, dtype=np.float64)
    n = positions.shape[0]
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))
    if n < 2:
        return empty
    rmax = float(radii.max())
    reach = 2.0 * rmax * (1.0 + max_gap) if relative else 2.0 * rmax + max_gap
    reach = max(reach, 0.0)
    if reach * 2.0 >= box.min():
        raise ValueError(
            f"near_pairs: search radius {reach:.4g} is more than half the smallest box length "
            f"{box.min():.4g}; use a larger box (more particles) or a smaller max_gap"
        )
    # cKDTree's periodic mode needs data in [0, L); Packing guarantees that.
    tree = cKDTree(positions, boxsize=box)
    pairs = tree.query_pairs(r=reach, output_type="ndarray")
    if pairs.shape[0] == 0:
        return empty
    i = pairs[:, 0].astype(np.int64)
    j = pairs[:, 1].astype(np.int64)
    swap = i > j
    i[swap], j[swap] = j[swap], i[swap].copy()
    rij = minimum_image(positions[j] - positions[i], box)
    dist = np.sqrt(np.einsum("ij,ij->i", rij, rij))
    sigma = radii[i] + radii[j]
    gap = (dist - sigma) / sigma if relative else dist - sigma
    keep = gap <= max_gap
    order = np.lexsort((j[keep], i[keep]))
    return i[keep][order], j[keep][order], gap[keep][order], rij[keep][order]


def naive_near_pairs(positions, radii, box, max_gap, relative=True):
    """Brute-force O(N²) reference for :func:`near_pairs` (tests only)."""
    positions = np.asarray(positions, dtype=np.float64)
    n = positions.shape[0]
    out_i, out_j, out_g = [], [], []
    for a in range(n):
        for b in range(a + 1, n):
            d = minimum_image(positions[b] - positions[a], box)
            dist = float(np.sqrt(d @ d))
            s = radii[a] + radii[b]
            g = (dist - s) / s if relative else dist - s
            if g <= max_gap:
                out_i.append(a)
                out_j.append(b)
                out_g.append(g)
    return np.array(out_i, np.int64), np.array(out_j, np.int64), np.array(out_g)


#: Deepest overlap accepted in an input packing, as a fraction of the smaller diameter of the pair.
#: LS packings overlap by ≤ ~1e-15 of a diameter (round-off; measured on data_small/), relaxed
#: Hertz packings by what their pressure presses in (1.3–2.3e-4 in docs/paper-sweep, glass at
#: 10 kPa; the relax tests start from 5 %); 10 % is far beyond any elastic contact (Hertz needs the
#: contact radius √(Rδ) ≪ R) and refuses damaged or wrongly scaled files (e.g. radii in the wrong unit).
MAX_INPUT_OVERLAP = 0.10


def check_overlaps(positions, radii, box, max_overlap: float = MAX_INPUT_OVERLAP, what: str = "packing") -> float:
    """Refuse a packing whose spheres overlap deeper than ``max_overlap`` of the smaller diameter.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        Centres, wrapped into ``[0, L)``.
    radii : ndarray, shape (N,)
    box : ndarray, shape (3,)
    max_overlap : float
        Largest accepted overlap ``δ_ij = R_i + R_j − r_ij`` divided by ``2 min(R_i, R_j)``
        (default :data:`MAX_INPUT_OVERLAP`).
    what : str
        Named in the message (a file name, ``"input packing"``, ...).

    Returns
    -------
    float
        The deepest relative overlap found (0 if none), over all pairs and periodic
        images, including a sphere with its own image (a box length below its diameter).

    Raises
    ------
    ValueError
        Naming the deepest pair, its overlap, the number of such pairs and the tolerance.
    """
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    box = np.asarray(box, dtype=np.float64)
    n = positions.shape[0]
    if n == 0:
        return 0.0
    worst, pair = 0.0, None
    own = (2.0 * radii - box.min()) / (2.0 * radii)
    if own.max() > 0.0:
        k = int(np.argmax(own))
        worst, pair = float(own[k]), (k, k)
    try:
        i, j, gap, _ = near_pairs(positions, radii, box, 0.0, relative=False)
    except ValueError:  # a box narrower than two diameters: every pair by brute force (small N)
        i, j, gap = naive_near_pairs(positions, radii, box, 0.0, relative=False)
    count = int(np.sum(own > max_overlap))
    if gap.size:
        rel = -gap / (2.0 * np.minimum(radii[i], radii[j]))
        count += int(np.sum(rel > max_overlap))
        k = int(np.argmax(rel))
        if rel[k] > worst:
            worst, pair = float(rel[k]), (int(i[k]), int(j[k]))
    if worst > max_overlap:
        a, b = pair
        whom = f"sphere {a} overlaps its own periodic image" if a == b else f"spheres {a} and {b} overlap"
        raise ValueError(
            f"{what}: {whom} by {worst:.3g} of the smaller diameter ({count} pair(s) beyond the "
            f"tolerance {max_overlap:g}); hard-sphere input must not overlap and relaxed packings "
            "overlap by ~1e-4, so the positions, radii or box are wrong (e.g. radii in another "
            "length unit): fix the file"
        )
    return worst
