"""Protocols: how a scene's starting state is prepared before the relaxation.

- ``rcp`` (RCP line): start from a near-jammed hard-sphere packing (φ ≈ 0.64,
  geometric z ≈ 6, e.g. from ``coordinon generate``), *unjam* it by an affine
  expansion that lowers φ by ``protocol.unjam_dphi``, then re-jam it with
  friction μ under the pressure servo at the (low) target pressure.  The
  geometry barely changes, so φ stays ≈ 0.64 while the mechanical Z falls with μ.
- ``rlp`` (RLP line): start from a dilute random configuration (random
  sequential addition at ``input.phi`` ≈ 0.3, ``input.n`` grains, ``input.seed``)
  and compress it slowly (inertial number ≤ ``max_inertial_number``) with
  friction μ to the target pressure; φ and Z both fall with μ.
- ``settle``: a dilute random start between flat walls at z = 0 and z = L_z
  settles under gravity.
- ``relax``: the input packing is relaxed as it is.
"""

from __future__ import annotations

import math

import numpy as np

from hardpack.packing import Packing


def random_dilute(
    n: int, phi: float, seed: int, radius: float = 0.5, aspect_z: float = 1.0, walls: bool = False
) -> Packing:
    """Non-overlapping random spheres (random sequential addition).

    Parameters
    ----------
    n : int
        Number of grains (≥ 2).
    phi : float
        Packing fraction, ≤ 0.35 recommended (RSA saturates at φ ≈ 0.38).
    seed : int
    radius : float
        Grain radius, length unit (default 0.5: unit mean diameter).
    aspect_z : float
        L_z / L_x.
    walls : bool
        z is bounded by walls (centres kept at least one radius inside).

    Returns
    -------
    Packing
        With ``info`` keys ``start="random_sequential_addition"``, ``seed``, ``phi_init``.

    Raises
    ------
    ValueError
        If RSA cannot place every grain (φ too high).
    """
    from ._kernels_init import rsa_fill

    if n < 2:
        raise ValueError(f"input.n: need at least 2 grains, got {n}")
    if not (0.0 < phi <= 0.45):
        raise ValueError(f"input.phi: must be in (0, 0.45], got {phi}")
    vol = n * 4.0 / 3.0 * math.pi * radius**3 / phi
    lx = (vol / aspect_z) ** (1.0 / 3.0)
    box = np.array([lx, lx, lx * aspect_z])
    R = np.full(n, float(radius))
    out = np.zeros((n, 3))
    periodic = np.array([True, True, not walls])
    zlo, zhi = (radius, box[2] - radius) if walls else (0.0, box[2])
    placed = rsa_fill(R, box, periodic, zlo, zhi, int(seed), int(2000 * n + 100000), out)
    if placed < n:
        raise ValueError(
            f"input.phi: random sequential addition placed only {placed} of {n} grains at phi={phi}; use phi <= 0.35"
        )
    if walls:
        # keep z strictly inside [0, L_z) for the periodic Packing convention
        out[:, 2] = np.clip(out[:, 2], 0.0, np.nextafter(box[2], 0.0))
    return Packing(out, R, box, info={"start": "random_sequential_addition", "seed": int(seed), "phi_init": float(phi)})


def unjam(positions: np.ndarray, box: np.ndarray, radii: np.ndarray, dphi: float):
    """Affinely expand a packing so that φ drops by ``dphi`` (RCP-line unjamming).

    Returns
    -------
    positions, box : ndarray
        Scaled by s = (φ / (φ − dφ))^{1/3}.
    """
    phi = 4.0 / 3.0 * math.pi * float(np.sum(radii**3)) / float(np.prod(box))
    if dphi <= 0:
        return positions.copy(), box.copy()
    if dphi >= phi:
        raise ValueError(f"protocol.unjam_dphi: {dphi} is not below the packing's φ = {phi:.4f}")
    s = (phi / (phi - dphi)) ** (1.0 / 3.0)
    return positions * s, box * s


def starting_packing(scene) -> Packing:
    """The packing a scene starts from when none is given: its input file or its random start."""
    from hardpack import read

    if scene.input_packing is not None:
        return read(scene.input_packing)
    if scene.n is None:
        raise ValueError(f"{scene.path or 'scene'}: input: give input.packing or input.n/input.phi")
    walls = "gravity" in scene.effects
    return random_dilute(scene.n, scene.phi_init, scene.seed, aspect_z=3.0 if walls else 1.0, walls=walls)
