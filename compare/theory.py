"""The isostatic-ensemble theory of Song, Wang & Makse: closed forms and the phase diagram.

Theory-to-code map (equation labels of ``theory-of-random-packings.tex``):

- Eq. (hamil): w(z) = 2√3 / z                      → :func:`w_of_z`
- φ = 1/(w + 1) = z/(z + 2√3)                      → :func:`phi_of_z`, inverse :func:`z_of_phi`
- φ_RCP = 6/(6 + 2√3) (X = 0), φ_RLP = 4/(4 + 2√3) → :data:`PHI_RCP`, :data:`PHI_RLP`
- Eq. (g): g(z) = h_z^z                             → :func:`density_of_states`
- Eq. (partition): Z_iso(X) = ∫_Z^6 e^{−w(z)/X} g(z) dz → :func:`partition_function`
- ⟨w⟩(Z; X) = ∫ w e^{−w/X} g dz / Z_iso and φ(Z; X) = 1/(⟨w⟩ + 1),
  the iso-compactivity lines                        → :func:`phi_iso_x`
- the triangle of Fig. 1b (RCP line φ = φ_RCP, RLP line φ = Z/(Z + 2√3),
  G-line Z = 4)                                     → :func:`triangle`
- X from a measured (Z, φ)                          → :func:`estimate_compactivity`

Units: volumes are reduced by the grain volume V_g (as in the paper, V_g = 1),
so the compactivity X is in units of V_g.  It is handled through the inverse
compactivity β = 1/X: β → +∞ is X → 0⁺ (RCP line), β = 0 is X = ∞, and
β < 0 are the negative compactivities where, for h_z of order one, the RLP
line is reached (X → 0⁻, Section V.A).

Numerics: the integrand exp(L(z)), L(z) = −β w(z) + z ln h_z, is computed
relative to its maximum on [Z, 6] (no overflow for any β) and integrated
with Gauss–Legendre panels that shrink geometrically towards the maximum, so
the peak of width ~1/|L'| or ~1/√|L''| is resolved for β up to ~1e12.
"""

from __future__ import annotations

import math

import numpy as np

#: 2√3, the constant of the volume function w(z) = 2√3/z (Eq. (hamil)).
TWO_SQRT3 = 2.0 * math.sqrt(3.0)
#: Random close packing, X = 0: φ_RCP = 6/(6 + 2√3) ≈ 0.634.
PHI_RCP = 6.0 / (6.0 + TWO_SQRT3)
#: Random loose packing, X = ∞ and Z = 4: φ_RLP = 4/(4 + 2√3) ≈ 0.536.
PHI_RLP = 4.0 / (4.0 + TWO_SQRT3)
#: Upper limit of the isostatic ensemble: z ≤ 2d = 6 (Eq. (coord1)).
Z_MAX = 6.0
#: Isostatic Z of infinitely rough spheres, the G-line.
Z_MIN = 4.0
#: Default h_z of Eq. (g); the paper only says it is small (a "Planck constant").
H_Z_DEFAULT = 1e-3

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


def w_of_z(z):
    """Eq. (hamil): mean reduced free volume w(z) = 2√3/z of a quasi-particle."""
    z = np.asarray(z, dtype=np.float64)
    return TWO_SQRT3 / z


def phi_of_z(z):
    """φ = z/(z + 2√3), i.e. 1/φ = w(z) + 1 with Eq. (hamil)."""
    z = np.asarray(z, dtype=np.float64)
    out = z / (z + TWO_SQRT3)
    return float(out) if out.ndim == 0 else out


def z_of_phi(phi):
    """Inverse of :func:`phi_of_z`: z = 2√3 φ/(1 − φ)."""
    phi = np.asarray(phi, dtype=np.float64)
    out = TWO_SQRT3 * phi / (1.0 - phi)
    return float(out) if out.ndim == 0 else out


def density_of_states(z, h_z: float = H_Z_DEFAULT):
    """Eq. (g): g(z) = h_z^z."""
    return np.power(float(h_z), np.asarray(z, dtype=np.float64))


def _check_Z(Z):
    Z = float(Z)
    if not (0.0 < Z <= Z_MAX) or not math.isfinite(Z):
        raise ValueError(f"Z: mechanical coordination must lie in (0, {Z_MAX}], got {Z!r}")
    return Z


def _check_h(h_z):
    h = float(h_z)
    if not (h > 0.0) or not math.isfinite(h):
        raise ValueError(f"h_z: must be finite and > 0, got {h_z!r}")
    return h


def _beta(X):
    X = float(X)
    if X == 0.0:
        raise ValueError("X: X = 0 is the RCP limit; pass a small positive X (or use PHI_RCP)")
    if math.isnan(X):
        raise ValueError("X: got nan")
    return 0.0 if math.isinf(X) else 1.0 / X


def _panels(Z, beta, lnh):
    """Nodes and weights on [Z, 6] graded towards the maximum of L(z) = −β·2√3/z + z ln h."""
    a, b = Z, Z_MAX

    # L'(z) = β 2√3/z² + ln h ; L''(z) = −2 β 2√3 / z³
    def dL(z):
        return beta * TWO_SQRT3 / z**2 + lnh

    # maximiser of L on [a, b]
    zs = [a, b]
    if beta > 0 and lnh < 0:
        zc = math.sqrt(beta * TWO_SQRT3 / -lnh)
        if a < zc < b:
            zs.append(zc)
    L = lambda z: -beta * TWO_SQRT3 / z + z * lnh  # noqa: E731
    zmax = max(zs, key=L)
    curv = abs(2.0 * beta * TWO_SQRT3 / zmax**3)
    slope = abs(dL(zmax))
    scale = min(b - a, 1.0 / max(slope, math.sqrt(curv), 1e-300))
    scale = max(scale, (b - a) * 1e-15)
    # geometric panels outward on each side
    nodes, weights = [], []
    for side, end in ((-1.0, a), (1.0, b)):
        length = abs(end - zmax)
        if length <= 0:
            continue
        cuts = [0.0]
        step = scale / 4.0
        while cuts[-1] < length:
            cuts.append(min(length, cuts[-1] + step))
            step *= 2.0
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            t = mid + half * _GL_X
            nodes.append(zmax + side * t)
            weights.append(half * _GL_W)
    return np.concatenate(nodes), np.concatenate(weights), L(zmax)


def _moments(Z, beta, h_z):
    lnh = math.log(h_z)
    z, wq, Lmax = _panels(Z, beta, lnh)
    w = TWO_SQRT3 / z
    f = np.exp(-beta * w + z * lnh - Lmax) * wq
    s0 = f.sum()
    return s0, float((f * w).sum() / s0), Lmax


def partition_function(Z, X, h_z: float = H_Z_DEFAULT, log: bool = False):
    """Eq. (partition): Z_iso(X) = ∫_Z^6 exp(−w(z)/X) h_z^z dz.

    Parameters
    ----------
    Z : float
        Mechanical coordination, lower limit of the integral (4 ≤ Z ≤ 6 in the theory).
    X : float
        Compactivity in units of V_g; ``inf`` allowed, negative values allowed.
    h_z : float
        Constant of Eq. (g).
    log : bool
        Return ln Z_iso (use for large 1/|X|, where Z_iso under- or overflows).
    """
    s0, _, Lmax = _moments(_check_Z(Z), _beta(X), _check_h(h_z))
    lz = math.log(s0) + Lmax
    return lz if log else math.exp(lz)


def mean_w(Z, X, h_z: float = H_Z_DEFAULT) -> float:
    """⟨w⟩(Z; X) = −∂ ln Z_iso/∂(1/X): the ensemble mean of Eq. (hamil)'s w(z)."""
    Z = _check_Z(Z)
    if Z == Z_MAX:
        return TWO_SQRT3 / Z_MAX
    return _moments(Z, _beta(X), _check_h(h_z))[1]


def phi_iso_x(Z, X, h_z: float = H_Z_DEFAULT):
    """The equation of state φ(Z; X) = 1/(⟨w⟩(Z; X) + 1): iso-compactivity lines.

    Parameters
    ----------
    Z : float or array_like
        Mechanical coordination numbers (0 < Z ≤ 6).
    X : float
        Compactivity (units of V_g); ``np.inf`` gives the X = ∞ line.
    h_z : float

    Returns
    -------
    float or ndarray like ``Z``

    Notes
    -----
    Limits: X → 0⁺ gives φ_RCP for every Z (the RCP line); X → ∞ with
    h_z → 0 gives Z/(Z + 2√3) (the RLP line); for finite h_z the X = ∞ line
    lies slightly above the RLP line, which is reached for X → 0⁻.
    """
    Zs = np.asarray(Z, dtype=np.float64)
    out = np.array([1.0 / (mean_w(z, X, h_z) + 1.0) for z in Zs.ravel()]).reshape(Zs.shape)
    return float(out) if out.ndim == 0 else out


def triangle(n_points: int = 64):
    """Boundary of the phase-diagram region in the (Z, φ) plane, shape (n_points + 1, 2).

    The region of Fig. 1b ("the yellow triangle") is bounded by the RLP line
    φ = Z/(Z + 2√3) from (4, φ_RLP) to (6, φ_RCP), sampled at ``n_points``
    values of Z (it is curved, so its end points alone would cut the region),
    the RCP line φ = φ_RCP back to (4, φ_RCP), and the G-line Z = 4, which
    closes the polygon.  The first and last rows are the corners (4, φ_RLP)
    and (4, φ_RCP).
    """
    if n_points < 2:
        raise ValueError(f"n_points: need at least 2 samples of the RLP line, got {n_points}")
    Z = np.linspace(Z_MIN, Z_MAX, n_points)
    rlp = np.column_stack([Z, phi_of_z(Z)])
    return np.vstack([rlp, [[Z_MIN, PHI_RCP]]])


def estimate_compactivity(Z, phi, h_z: float = H_Z_DEFAULT) -> float:
    """Compactivity X (units of V_g) such that φ(Z; X) equals the measured φ.

    φ(Z; X) increases monotonically with β = 1/X (d⟨w⟩/dβ = −Var w < 0), so
    the root in β is unique and found by bracketing.

    Returns
    -------
    float
        X; ``0.0`` if φ ≥ φ_RCP (on or above the RCP line), ``-0.0`` if
        φ ≤ Z/(Z + 2√3) (on or below the RLP line, X → 0⁻), ``nan`` if Z is
        outside (0, 6) or φ is not finite.
    """
    from scipy.optimize import brentq

    Z = float(Z)
    phi = float(phi)
    if not (math.isfinite(Z) and math.isfinite(phi)) or not (0.0 < Z < Z_MAX):
        return float("nan")
    h = _check_h(h_z)
    if phi >= PHI_RCP:
        return 0.0
    if phi <= Z / (Z + TWO_SQRT3):
        return -0.0
    target = 1.0 / phi - 1.0

    def f(beta):
        return _moments(Z, beta, h)[1] - target

    lo, hi = -1.0, 1.0
    while f(hi) > 0:
        hi *= 4.0
        if hi > 1e15:
            return 0.0
    while f(lo) < 0:
        lo *= 4.0
        if lo < -1e15:
            return -0.0
    beta = brentq(f, lo, hi, xtol=1e-12, rtol=1e-12, maxiter=200)
    return math.inf if beta == 0 else 1.0 / beta
