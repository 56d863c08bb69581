"""Voronoi volumes: exact periodic cells (freud / voro++) and the paper's Eq. (vor1).

Definitions (Song, Wang & Makse, "Theory of random packings"; Nature 453, 629 (2008)):

- Eq. (vor1): the Voronoi volume of particle i written in terms of the
  contact-network vectors r_ij,

      W_i^vor = (1/3) ∮ ρ_i(ŝ)³ ds,   ρ_i(ŝ) = min_{ŝ·r̂_ij > 0} r_ij / (2 ŝ·r̂_ij),

  where ρ_i(ŝ) is the distance from the centre of i to its cell boundary along
  the direction ŝ.  :class:`VoronoiQuadrature` evaluates the integral with a
  quadrature over K directions.
- Eq. (vor2): the orientational volume W_i^s = V_g (ρ_i(ŝ)/R)³ (the volume
  of the sphere reaching the boundary along ŝ, in units where the grain
  volume is V_g) and its reduced free part w^s = (W_i^s − V_g)/V_g.  Because
  (1/4π)∮ W_i^s ds = W_i^vor, the direction average of w^s is
  W_i^vor/V_g − 1.
- Eq. (hamil): the mean-field law ⟨w^s⟩ = 2√3/z with the geometrical
  coordination number z (compared packing by packing in :mod:`compare.analyze`).

Polydisperse packings: the cells here are those of the *centres* (the
bisector planes r_ij/2 of Eq. (vor1), which is what freud computes); reduced
volumes use each particle's own V_g,i = (4/3)π R_i³.  The radical (Laguerre)
tessellation, the natural extension for unequal radii, is not implemented.

Units: volumes are in the packing's length unit cubed.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import check_distinct, check_positive, need
from ._kernels_voronoi import cell_volumes, csr_order, face_vectors, halfspace_volumes_both, plane_rows, ray_lengths


def _dodecahedron_ratio() -> float:
    # Regular dodecahedron with inradius 1: r_in = (a/2) sqrt((25 + 11√5)/10), V = (15 + 7√5)/4 a³.
    s5 = math.sqrt(5.0)
    a = 2.0 / math.sqrt((25.0 + 11.0 * s5) / 10.0)
    vol = (15.0 + 7.0 * s5) / 4.0 * a**3
    return vol / (4.0 / 3.0 * math.pi)


#: Volume of the regular dodecahedron circumscribing a sphere, divided by the sphere volume
#: (≈ 1.3251): the smallest Voronoi cell of a sphere with 12 touching neighbours.  Aste et al.,
#: EPL 79, 24003 (2007), use V_min = 0.694 d³ for monodisperse packings (= 1.3251 V_g).
DODECAHEDRON_RATIO = _dodecahedron_ratio()


def fibonacci_directions(n: int, seed: int | None = None):
    """Quasi-uniform unit directions on the sphere (Fibonacci spiral), equal weights.

    Parameters
    ----------
    n : int
        Number of directions K (≥ 1).
    seed : int, optional
        If given, the whole set is turned by a random rotation drawn from this
        seed (removes any alignment with a lattice).

    Returns
    -------
    dirs : ndarray, shape (K, 3)
        Unit vectors.
    weights : ndarray, shape (K,)
        Solid-angle weights 4π/K (they sum to 4π).
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n_directions: expected an integer >= 1, got {n!r}")
    n = int(n)
    k = np.arange(n, dtype=np.float64) + 0.5
    cos_t = 1.0 - 2.0 * k / n
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t**2))
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    dirs = np.column_stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t])
    if seed is not None:
        from scipy.spatial.transform import Rotation

        dirs = Rotation.random(random_state=np.random.default_rng(seed)).apply(dirs)
    return dirs, np.full(n, 4.0 * math.pi / n)


def _freud_box_points(packing):
    """freud box and points in units of the mean spacing ℓ = (V/N)^(1/3), and ℓ.

    voro++ uses absolute tolerances (~1e-11 on squared lengths), so lengths are
    scaled to O(1) first; results are scaled back by the caller.
    """
    import freud

    ell = (packing.volume / packing.n) ** (1.0 / 3.0)
    box = freud.box.Box(*(packing.box / ell))
    # freud's box is centred on the origin: shift [0, L) to [-L/2, L/2).
    pts = box.wrap((packing.positions - packing.box / 2.0) / ell)
    return box, pts, ell


class Voronoi:
    """Exact periodic Voronoi cells of the sphere centres (freud's voro++, refined in float64).

    Parameters
    ----------
    refine : bool
        freud works in single precision (relative volume errors ~1e-6 that grow
        like N^(1/3)).  With ``refine=True`` (default) the face list found by
        freud is kept, the neighbour vectors are recomputed in float64 from the
        positions, and each cell is rebuilt as the intersection of its
        bisector half-spaces (numba kernel
        :func:`compare._kernels_voronoi.halfspace_volumes`), giving volumes
        exact to ~1e-14.  ``refine=False`` returns freud's volumes (cost of
        each in docs/analysis.md).
    progress : bool
        Progress lines on stderr (about every 2 s) during the refinement.

    Attributes (after :meth:`compute`)
    ----------------------------------
    volumes : ndarray, shape (N,)
        Cell volumes, length unit cubed; they tile the box.
    reduced_volumes : ndarray, shape (N,)
        W_i / V_g,i with V_g,i = (4/3)π R_i³.
    neighbor_counts : ndarray of int, shape (N,)
        Number of faces of each cell.
    neighbor_i, neighbor_j : ndarray of int64, shape (M,)
        One row per face (a pair can appear more than once in a small periodic box).
    neighbor_vectors : ndarray, shape (M, 3)
        Vector from centre i to the image of j across that face, length unit (float64).
    face_areas : ndarray, shape (M,)
        Face areas from freud (single precision).
    """

    def __init__(self, refine: bool = True, progress: bool = False):
        self.refine = bool(refine)
        self.progress = bool(progress)
        self._volumes = None

    def __repr__(self) -> str:
        return f"Voronoi(refine={self.refine}, progress={self.progress})"

    def compute(self, packing) -> Voronoi:
        """Compute the cells of ``packing`` (a :class:`hardpack.Packing`)."""
        from ._freud_cells import tessellate
        from ._progress import Progress

        prog = Progress("voronoi", enabled=self.progress)
        check_distinct(packing)
        box, pts, ell = _freud_box_points(packing)
        # in a child process if another library's voro++ shadows freud's (compare._freud_cells)
        i, j, fvec, weights, fvol = tessellate(np.array([box.Lx, box.Ly, box.Lz]), pts)
        # float64 image vectors: the same periodic image as freud's, from float64 positions
        vec = face_vectors(packing.positions, packing.box, i, j, fvec, ell)
        del fvec
        self._planes = None
        self._vg = 4.0 / 3.0 * np.pi * packing.radii**3
        self._i, self._j, self._vec = i, j, vec
        self._areas = weights * ell**2
        self._counts = np.bincount(i, minlength=packing.n).astype(np.int64)
        if self.refine:
            # faces seen from one side only (single-precision inconsistencies): list both sides
            # (own rows, then the other cells' rows reversed: the planes of the CSR of the
            # concatenated lists, in the same order, without storing it); the kernel skips the
            # exact duplicates this creates
            start, unit, offset = self._plane_csr()
            row = np.empty_like(self._perm)
            row[self._perm] = np.arange(row.size)
            rstart, rperm = csr_order(packing.n, j)
            rrow = row[rperm]
            del row, rperm
            self._volumes = np.empty(packing.n)
            for a, b, _, _, _ in _chunks(start, 100000):
                self._volumes[a:b] = halfspace_volumes_both(
                    start[a : b + 1], unit, offset, rstart[a : b + 1], rrow, 1e-9 * ell
                )
                prog.say(f"float64 cells {b}/{packing.n}")
            if not np.all(np.isfinite(self._volumes)):
                bad = int(np.flatnonzero(~np.isfinite(self._volumes))[0])
                raise RuntimeError(f"Voronoi: the float64 rebuild of cell {bad} failed; use Voronoi(refine=False)")
        else:
            self._volumes = fvol * ell**3
        return self

    def _plane_csr(self):
        """The face planes (start, unit, offset) of :func:`_csr_from_pairs` for this tessellation, cached."""
        if self._planes is None:
            start, self._perm = csr_order(self._counts.size, self._i)
            self._planes = (start, *plane_rows(self._vec, self._perm))
        return self._planes

    volumes = property(lambda self: need(self, "_volumes"), doc="Cell volumes (N,), length³.")
    reduced_volumes = property(lambda self: need(self, "_volumes") / self._vg, doc="W_i / V_g,i (N,).")
    neighbor_counts = property(lambda self: (need(self, "_volumes"), self._counts)[1], doc="Faces per cell (N,).")
    neighbor_i = property(lambda self: (need(self, "_volumes"), self._i)[1])
    neighbor_j = property(lambda self: (need(self, "_volumes"), self._j)[1])
    neighbor_vectors = property(lambda self: (need(self, "_volumes"), self._vec)[1])
    face_areas = property(lambda self: (need(self, "_volumes"), self._areas)[1])


def naive_halfspace_volumes(n, i, vec):
    """Reference for the refinement kernel: each cell {x : x·v_m ≤ |v_m|²/2} by scipy/qhull (slow)."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    order = np.argsort(i, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=start[1:])
    hs_all = np.column_stack([vec[order], -0.5 * np.einsum("ij,ij->i", vec[order], vec[order])])
    return np.array(
        [
            ConvexHull(HalfspaceIntersection(hs_all[start[a] : start[a + 1]], np.zeros(3)).intersections).volume
            for a in range(n)
        ]
    )


def _chunks(start, size=20000):
    """Row ranges [a, b) of at most ``size`` particles, and the CSR ``start`` rebased to each."""
    n = start.shape[0] - 1
    for a in range(0, n, size):
        b = min(n, a + size)
        yield a, b, start[a : b + 1] - start[a], start[a], start[b]


def _csr_from_pairs(n, i, vec):
    """Rows of particle a (stable order): ``start`` (n + 1,), unit vectors (M, 3), bisector offsets |v|/2 (M,)."""
    start, perm = csr_order(n, np.ascontiguousarray(i, dtype=np.int64))
    unit, offset = plane_rows(np.ascontiguousarray(vec, dtype=np.float64), perm)
    return start, unit, offset


class VoronoiQuadrature:
    """Eq. (vor1) by quadrature over directions ŝ, and Eq. (vor2)'s W^s and w^s.

    Parameters
    ----------
    n_directions : int
        Number K of quadrature directions (Fibonacci spiral, equal weights
        4π/K).  The error of the cell volumes falls roughly as K^-1 (measured
        table in ``docs/analysis.md``); K = 400 gives about 0.1 % per cell on
        jammed packings.
    neighbors : {"voronoi", "cutoff"}
        Candidate j of the minimum in Eq. (vor1).  ``"voronoi"`` uses the
        face neighbours of the exact cells (the minimum over all particles is
        always attained on a face neighbour, so this is exact and cheap);
        ``"cutoff"`` uses every particle with centre distance below
        ``cutoff`` mean diameters (independent of voro++; exact only if the
        cutoff exceeds twice the largest cell radius).
    cutoff : float
        Centre-distance cutoff for ``neighbors="cutoff"``, in mean diameters.
    seed : int or None
        Seed of the random rotation of the direction set and of the random
        direction per particle used for the single-direction w^s.
    progress : bool
        Progress lines on stderr (about every 2 s).

    Notes
    -----
    Results: ``volumes`` (N,) W_i^vor; ``ws`` (N,) direction-averaged
    reduced free volume W_i^vor/V_g,i − 1; ``ws_mean`` ⟨w^s⟩ over particles
    and directions (Eq. (hamil) compares it with 2√3/z); ``ws_single`` (N,)
    w^s of Eq. (vor2) along one random direction per particle (its
    distribution over particles is that of the quasi-particle volume).
    """

    _MODES = ("voronoi", "cutoff")

    def __init__(
        self,
        n_directions: int = 400,
        neighbors: str = "voronoi",
        cutoff: float = 2.0,
        seed: int | None = 0,
        progress: bool = False,
    ):
        if int(n_directions) != n_directions or n_directions < 1:
            raise ValueError(f"n_directions: expected an integer >= 1, got {n_directions!r}")
        if neighbors not in self._MODES:
            raise ValueError(f"neighbors: expected one of {self._MODES}, got {neighbors!r}")
        self.n_directions = int(n_directions)
        self.neighbors = neighbors
        self.cutoff = check_positive("cutoff", cutoff)
        self.seed = seed
        self.progress = bool(progress)
        self._volumes = None

    def __repr__(self) -> str:
        return (
            f"VoronoiQuadrature(n_directions={self.n_directions}, neighbors={self.neighbors!r}, "
            f"cutoff={self.cutoff!r}, seed={self.seed!r}, progress={self.progress})"
        )

    def _candidates(self, packing, voronoi):
        if self.neighbors == "voronoi":
            if voronoi is None:
                voronoi = Voronoi().compute(packing)
            return voronoi.neighbor_i, voronoi.neighbor_vectors
        from scipy.spatial import cKDTree

        from hardpack.box import minimum_image

        check_distinct(packing)
        rc = self.cutoff * packing.mean_diameter
        if 2.0 * rc >= packing.box.min():
            raise ValueError(
                f"cutoff: {self.cutoff} mean diameters is more than half the smallest box length; "
                "use neighbors='voronoi' for small boxes"
            )
        pairs = cKDTree(packing.positions, boxsize=packing.box).query_pairs(rc, output_type="ndarray")
        a = pairs[:, 0].astype(np.int64)
        b = pairs[:, 1].astype(np.int64)
        v = minimum_image(packing.positions[b] - packing.positions[a], packing.box)
        return np.concatenate([a, b]), np.concatenate([v, -v])

    def compute(self, packing, voronoi: Voronoi | None = None) -> VoronoiQuadrature:
        """Evaluate Eq. (vor1) and Eq. (vor2) for every particle.

        Parameters
        ----------
        packing : hardpack.Packing
        voronoi : Voronoi, optional
            Already computed exact cells of the same packing (their face
            neighbours are reused).
        """
        n = packing.n
        if self.neighbors == "voronoi" and voronoi is not None:
            start, unit, offset = voronoi._plane_csr()  # the planes the refinement used
        else:
            i, vec = self._candidates(packing, voronoi)
            start, unit, offset = _csr_from_pairs(n, i, vec)
        dirs, weights = fibonacci_directions(self.n_directions, self.seed)
        from ._progress import Progress

        prog = Progress("Eq. (vor1) quadrature", enabled=self.progress)
        vol = np.empty(n)
        reach = np.empty(n)
        for a, b, st, m0, m1 in _chunks(start):
            vol[a:b], reach[a:b] = cell_volumes(st, unit[m0:m1], offset[m0:m1], dirs, weights)
            prog.say(f"{b}/{n} cells")
        if self.neighbors == "cutoff":
            # a particle beyond r_c can only cut a ray longer than r_c / 2
            rc = self.cutoff * packing.mean_diameter
            bad = np.flatnonzero(~(reach <= rc / 2.0))
            if bad.size:
                raise ValueError(
                    f"cutoff: the cell of particle {int(bad[0])} reaches {reach[bad[0]]:.4g} from its "
                    f"centre, more than half the cutoff ({self.cutoff} mean diameters = {rc:.4g}), so "
                    f"farther particles may cut it ({bad.size} such cells); raise cutoff or use "
                    "neighbors='voronoi'"
                )
        rng = np.random.default_rng(self.seed)
        one = rng.normal(size=(n, 3))
        one /= np.linalg.norm(one, axis=1)[:, None]
        rho = ray_lengths(start, unit, offset, one)
        r = packing.radii
        self._vg = 4.0 / 3.0 * np.pi * r**3
        self._volumes = vol
        self._ws_single = (rho / r) ** 3 - 1.0  # Eq. (vor2): W^s/V_g − 1 with W^s = V_g (ρ/R)³
        self._ws = vol / self._vg - 1.0
        return self

    volumes = property(lambda self: need(self, "_volumes"), doc="W_i^vor of Eq. (vor1), (N,), length³.")
    ws = property(
        lambda self: (need(self, "_volumes"), self._ws)[1],
        doc="Direction-averaged w^s = W_i^vor/V_g,i − 1, (N,), dimensionless.",
    )
    ws_single = property(
        lambda self: (need(self, "_volumes"), self._ws_single)[1],
        doc="w^s of Eq. (vor2) along one random direction per particle, (N,).",
    )

    @property
    def ws_mean(self) -> float:
        """⟨w^s⟩ over particles and directions (compare with 2√3/z, Eq. (hamil))."""
        return float(np.mean(self.ws))


def kgamma_fit(reduced_volumes, v_min: float = DODECAHEDRON_RATIO) -> dict:
    """k-Gamma fit of the Voronoi volume distribution (Aste et al., EPL 79, 24003, 2007).

    The free volumes x = v − v_min (v = W/V_g) follow

        P(v) = k^k / Γ(k) · (v − v_min)^(k−1) / (⟨v⟩ − v_min)^k · exp(−k (v − v_min)/(⟨v⟩ − v_min)),

    and k is fixed by the first two moments, k = (⟨v⟩ − v_min)² / var(v)
    (Aste et al. find k ≈ 12 near random close packing).

    Parameters
    ----------
    reduced_volumes : array_like, shape (N,)
        Cell volumes divided by the grain volume V_g.
    v_min : float
        Smallest cell volume in units of V_g (default: the dodecahedron
        circumscribing the sphere, 1.3251).

    Returns
    -------
    dict with ``k``, ``v_mean``, ``v_min``, ``v_std``, ``n``.
    """
    v = np.asarray(reduced_volumes, dtype=np.float64)
    if v.ndim != 1 or v.size < 2:
        raise ValueError(f"reduced_volumes: need a 1-d array of at least 2 volumes, got shape {v.shape}")
    mean = float(v.mean())
    var = float(v.var(ddof=1))
    k = (mean - v_min) ** 2 / var if var > 0 else float("inf")
    return {"k": k, "v_mean": mean, "v_min": float(v_min), "v_std": math.sqrt(var), "n": int(v.size)}


def kgamma_pdf(v, k: float, v_mean: float, v_min: float = DODECAHEDRON_RATIO):
    """The k-Gamma density of :func:`kgamma_fit` at reduced volumes ``v`` (0 below v_min)."""
    from scipy.special import gammaln

    v = np.asarray(v, dtype=np.float64)
    scale = (v_mean - v_min) / k
    x = (v - v_min) / scale
    out = np.zeros_like(v)
    pos = x > 0
    out[pos] = np.exp((k - 1.0) * np.log(x[pos]) - x[pos] - gammaln(k)) / scale
    return out
