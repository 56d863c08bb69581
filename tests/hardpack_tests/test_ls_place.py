"""Random sequential addition: no overlaps, reproducible, reports failure."""

import numpy as np

from hardpack._ls_place import rsa_place
from hardpack.neighbors import near_pairs


def test_rsa_places_without_overlap_and_reproducibly(rng):
    radii = rng.uniform(0.3, 0.7, 500)
    box = np.full(3, (np.pi * 4 / 3 * np.sum(radii**3) / 0.3) ** (1 / 3))
    pos, placed = rsa_place(radii, box, 11, 100000)
    assert placed == 500
    assert np.all((pos >= 0) & (pos < box))
    _, _, gap, _ = near_pairs(pos, radii, box, 0.0)
    assert gap.size == 0 or gap.min() > 0
    pos2, _ = rsa_place(radii, box, 11, 100000)
    np.testing.assert_array_equal(pos, pos2)


def test_rsa_reports_when_full():
    radii = np.full(200, 0.5)
    box = np.full(3, (np.pi / 6 * 200 / 0.5) ** (1 / 3))  # φ = 0.5 is beyond RSA jamming (0.38)
    _, placed = rsa_place(radii, box, 1, 2000)
    assert placed < 200
