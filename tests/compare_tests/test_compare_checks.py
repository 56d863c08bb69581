"""compare._checks: input validation shared by the analysis classes."""

import numpy as np
import pytest

from compare._checks import as_packing, check_distinct, check_positive, need
from hardpack import Packing


def test_check_distinct_periodic():
    # coincident through the periodic boundary: 0 and L − 1e-9
    p = Packing([[0.0, 1, 1], [3.0 - 1e-9, 1, 1], [2, 2, 2]], 0.1, 3.0)
    with pytest.raises(ValueError, match="particles 0 and 1 coincide"):
        check_distinct(p)
    check_distinct(Packing([[0.0, 1, 1], [1.0, 1, 1]], 0.1, 3.0))
    check_distinct(Packing([[0.0, 1, 1]], 0.1, 3.0))


def test_check_positive_and_need():
    assert check_positive("x", 2) == 2.0
    with pytest.raises(ValueError, match="x: must be finite and > 0"):
        check_positive("x", 0)
    with pytest.raises(ValueError, match="x"):
        check_positive("x", np.inf)
    with pytest.raises(TypeError, match="x: expected a number"):
        check_positive("x", "a")

    class Thing:
        _v = None

    with pytest.raises(AttributeError, match="Thing: call compute"):
        need(Thing(), "_v")


def test_as_packing(tmp_path):
    p = Packing([[0.0, 1, 1], [1.0, 1, 1]], 0.1, 3.0)
    assert as_packing(p) is p
    p.write(tmp_path / "a.h5")
    assert as_packing(tmp_path / "a.h5").n == 2
    with pytest.raises(ValueError, match="suffix"):
        as_packing(tmp_path / "a.txt")
    with pytest.raises(TypeError):
        as_packing(3)
