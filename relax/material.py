"""Grain material and the reduced units of the relaxer.

Defaults are the glass beads of the Makse-group simulations (Zhang & Makse,
PRE 72, 011301, 2005; Song, Wang & Makse, Nature 453, 629, 2008): shear modulus
G = 29 GPa, Poisson ratio ν = 0.2, grain radius 50 μm, density 2500 kg/m³.

Reduced units used inside the kernels
-------------------------------------
- length: the input packing's length unit, which is ``length_scale_m`` metres,
  chosen so that the mean grain radius equals ``Material.radius``;
- stress: G (so G = 1 in the kernels);
- mass: ρ ℓ³ with ℓ = ``length_scale_m`` (so ρ = 1);
- time: τ = ℓ √(ρ/G) (29.4 ns ≈ for the defaults with ℓ = 100 μm);
- force: G ℓ² (newtons = reduced × G ℓ²); energy: G ℓ³.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """Elastic grain material (one material for all grains).

    Parameters
    ----------
    shear_modulus : float
        G, Pa.
    poisson_ratio : float
        ν, dimensionless, in (-1, 0.5).
    radius : float
        Physical radius of a grain of mean size, m.  Sets the length scale.
    density : float
        ρ, kg/m³.
    """

    shear_modulus: float = 29e9
    poisson_ratio: float = 0.2
    radius: float = 50e-6
    density: float = 2500.0

    def __post_init__(self):
        for name in ("shear_modulus", "radius", "density"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"material.{name}: must be finite and > 0, got {v!r}")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise ValueError(f"material.poisson_ratio: must lie in (-1, 0.5), got {self.poisson_ratio!r}")

    @property
    def young_modulus(self) -> float:
        """E = 2G(1+ν), Pa."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)

    @property
    def effective_young_reduced(self) -> float:
        """Hertz effective modulus E* / G for two grains of this material.

        1/E* = 2 (1-ν²)/E, so E*/G = (1+ν) / (1-ν²) = 1/(1-ν)  (Johnson 1985, Eq. 4.26).
        """
        nu = self.poisson_ratio
        return 2.0 * (1.0 + nu) / (2.0 * (1.0 - nu * nu))

    @property
    def effective_shear_reduced(self) -> float:
        """Mindlin effective shear modulus G* / G for two grains of this material.

        1/G* = 2 · 2(2-ν)(1+ν)/E = 2(2-ν)/G, so G*/G = 1/(2(2-ν))  (as LAMMPS ``mindlin NULL``).
        """
        return 1.0 / (2.0 * (2.0 - self.poisson_ratio))

    def length_scale_m(self, mean_radius_input: float) -> float:
        """Metres per input length unit, so that the mean input radius becomes ``radius``."""
        return self.radius / mean_radius_input

    def time_unit_s(self, length_scale_m: float) -> float:
        """The reduced time unit τ = ℓ √(ρ/G), s."""
        return length_scale_m * math.sqrt(self.density / self.shear_modulus)

    def force_unit_n(self, length_scale_m: float) -> float:
        """The reduced force unit G ℓ², N."""
        return self.shear_modulus * length_scale_m**2
