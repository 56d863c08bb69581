import numpy as np
import pytest
from numpy.testing import assert_allclose

from hardpack import Packing


def test_monodisperse_scalar_radius_and_phi():
    p = Packing(np.zeros((4, 3)) + 0.5, 0.25, 2.0)
    assert p.n == 4 and len(p) == 4
    assert_allclose(p.packing_fraction, 4 * 4 / 3 * np.pi * 0.25**3 / 8.0, rtol=1e-15)
    assert_allclose(p.mean_diameter, 0.5)


def test_positions_are_wrapped_and_copied(rng):
    pos = rng.uniform(-3, 3, size=(50, 3))
    p = Packing(pos, np.full(50, 0.1), [1.0, 2.0, 1.5])
    assert np.all(p.positions >= 0) and np.all(p.positions < p.box)
    pos[:] = 0.0
    assert p.positions.max() > 0  # no aliasing of the caller's array


@pytest.mark.parametrize(
    "field,kwargs,match",
    [
        ("positions", dict(positions=np.full((2, 3), np.nan)), "positions: particle 0"),
        ("positions", dict(positions=np.zeros((2, 2))), r"positions: expected shape \('N', 3\)"),
        ("radii", dict(radii=np.array([0.1, -0.1])), "radii: particle 1"),
        ("radii", dict(radii=np.array([0.1, np.inf])), "radii: particle 1"),
        ("radii", dict(radii=np.array([0.1, 0.1, 0.1])), r"radii: expected shape \(2,\)"),
        ("velocities", dict(velocities=np.zeros((3, 3))), r"velocities: expected shape \(2, 3\)"),
    ],
)
def test_bad_input_names_the_field(field, kwargs, match):
    args = dict(positions=np.zeros((2, 3)), radii=np.array([0.1, 0.1]), box=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Packing(**args)


def test_string_positions_are_a_type_error():
    with pytest.raises(TypeError, match="positions"):
        Packing([["a", "b", "c"]], 0.1, 1.0)


def test_contacts_validated():
    p = Packing(np.zeros((3, 3)), 0.1, 1.0)
    with pytest.raises(ValueError, match="'i' and 'j'"):
        p.set_contacts({"i": [0]})
    with pytest.raises(ValueError, match=r"indices must lie in \[0, 3\)"):
        p.set_contacts({"i": [0], "j": [3]})
    with pytest.raises(ValueError, match="first axis must be M=1"):
        p.set_contacts({"i": [0], "j": [1], "fn": np.zeros((2, 3))})
    p.set_contacts({"i": [0], "j": [1], "fn": np.ones((1, 3))}, {"mu": 0.5})
    assert p.contacts["i"].dtype == np.int64 and p.contacts_attrs["mu"] == 0.5


def test_copy_is_deep():
    p = Packing(np.zeros((2, 3)), 0.1, 1.0, info={"history": [1, 2]}, particle_data={"flag": [True, False]})
    q = p.copy()
    q.positions[0, 0] = 0.5
    q.info["history"].append(3)
    q.particle_data["flag"][0] = False
    assert p.positions[0, 0] == 0.0 and p.info["history"] == [1, 2] and p.particle_data["flag"][0]


def test_no_exact_equality():
    p = Packing(np.zeros((2, 3)), 0.1, 1.0)
    assert (p == p.copy()) is False  # falls back to identity: compare arrays with tolerances instead
