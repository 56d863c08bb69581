import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hardpack.box import as_box, minimum_image, wrap


def test_scalar_box_is_cube():
    assert_array_equal(as_box(2.5), [2.5, 2.5, 2.5])


@pytest.mark.parametrize("bad", [[1, 2], [1, -1, 1], [1, np.nan, 1], 0.0])
def test_bad_box_rejected(bad):
    with pytest.raises(ValueError, match="box"):
        as_box(bad)


def test_wrap_is_half_open():
    box = np.array([1.0, 2.0, 3.0])
    # -1e-17 % 1.0 == 1.0 in floating point: wrap must map it to 0, not L.
    p = wrap(np.array([[-1e-17, 2.0, 3.0 + 1e-12], [-0.25, -4.5, 7.0]]), box)
    assert np.all(p >= 0) and np.all(p < box)
    assert_allclose(p[1], [0.75, 1.5, 1.0])


def test_minimum_image_bounds(rng):
    box = np.array([1.0, 2.0, 3.0])
    dr = rng.uniform(-10, 10, size=(1000, 3))
    m = minimum_image(dr, box)
    assert np.all(np.abs(m) <= box / 2 + 1e-12)
    # it only shifts by whole box vectors
    assert_allclose(np.round((dr - m) / box), (dr - m) / box, atol=1e-9)
