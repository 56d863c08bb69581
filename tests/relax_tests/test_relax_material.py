"""Material constants and reduced units."""

import math

import pytest

from relax.material import Material


def test_glass_bead_defaults_and_effective_moduli():
    m = Material()
    assert (m.shear_modulus, m.poisson_ratio, m.radius, m.density) == (29e9, 0.2, 50e-6, 2500.0)
    # E* = E / (2 (1 - ν²)) for two equal grains; in units of G: 1 / (1 - ν)
    assert m.effective_young_reduced * m.shear_modulus == pytest.approx(m.young_modulus / (2 * (1 - 0.04)))
    # G* = G / (2 (2 - ν))
    assert m.effective_shear_reduced == pytest.approx(1 / 3.6)
    ell = m.length_scale_m(0.5)
    assert ell == pytest.approx(1e-4)
    assert m.time_unit_s(ell) == pytest.approx(1e-4 * math.sqrt(2500 / 29e9))
    assert m.force_unit_n(ell) == pytest.approx(29e9 * 1e-8)


@pytest.mark.parametrize("kw", [{"shear_modulus": -1.0}, {"poisson_ratio": 0.5}, {"density": float("nan")}])
def test_bad_material(kw):
    with pytest.raises(ValueError, match="material"):
        Material(**kw)
