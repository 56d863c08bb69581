"""Damping prefactors of the effects."""

import math

import pytest

from relax.effects import ALL_EFFECTS, restitution_beta, rotates, tsuji_alpha


def test_restitution_beta_limits():
    assert restitution_beta(1.0) == 0.0
    e = 0.5
    assert restitution_beta(e) == pytest.approx(math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2))
    assert -1.0 <= restitution_beta(1e-9) < restitution_beta(0.9) < 0


def test_tsuji_alpha_is_zero_for_elastic_and_decreasing():
    assert abs(tsuji_alpha(1.0)) < 1e-3  # the fit vanishes (to its accuracy) at e = 1
    vals = [tsuji_alpha(e) for e in (0.1, 0.3, 0.5, 0.7, 0.9)]
    assert all(a > b for a, b in zip(vals, vals[1:]))


def test_rotation_only_with_friction_or_rolling():
    assert not rotates(frozenset({"hertz", "pressure"}))
    assert rotates(frozenset({"hertz", "friction"})) and rotates(frozenset({"hertz", "rolling"}))
    assert "hertz" in ALL_EFFECTS
