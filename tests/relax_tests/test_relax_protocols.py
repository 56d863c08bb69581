"""Starting states: random sequential addition and the RCP-line unjamming."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hardpack.neighbors import near_pairs
from relax.protocols import random_dilute, unjam


def test_random_dilute_has_no_overlap_and_the_asked_phi():
    p = random_dilute(500, 0.3, seed=4)
    assert p.n == 500 and abs(p.packing_fraction - 0.3) < 1e-12
    _, _, gap, _ = near_pairs(p.positions, p.radii, p.box, 0.0)
    assert gap.size == 0 or gap.min() >= 0.0
    q = random_dilute(500, 0.3, seed=4)
    assert_allclose(p.positions, q.positions, rtol=0, atol=0)  # seeded: reproducible


def test_random_dilute_between_walls():
    p = random_dilute(200, 0.2, seed=1, aspect_z=3.0, walls=True)
    assert np.all(p.positions[:, 2] >= 0.5 - 1e-12) and np.all(p.positions[:, 2] <= p.box[2] - 0.5 + 1e-12)


def test_random_dilute_rejects_impossible_phi():
    with pytest.raises(ValueError, match="input.phi"):
        random_dilute(100, 0.6, seed=1)


def test_unjam_lowers_phi_by_dphi():
    p = random_dilute(100, 0.3, seed=2)
    x, box = unjam(p.positions, p.box, p.radii, 0.01)
    phi = 4 / 3 * np.pi * np.sum(p.radii**3) / np.prod(box)
    assert_allclose(phi, 0.29, rtol=1e-12)
    assert_allclose(x / box, p.positions / p.box, rtol=1e-12)
    with pytest.raises(ValueError, match="unjam_dphi"):
        unjam(p.positions, p.box, p.radii, 0.5)
