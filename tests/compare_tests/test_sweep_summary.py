"""compare.sweep.summary: seed averages of a sweep index (mean ± s.e. per N, line, μ)."""

import math

import numpy as np
import pytest

from compare.sweep.summary import markdown, mean_se, seed_summary
from compare.theory import TWO_SQRT3


def _row(kind, seed, mu, phi, z_mech, status="done", converged=True, analysis=True):
    a = (
        {
            "phi": phi,
            "Z": z_mech,
            "Z_gz0": z_mech - 0.3,
            "z": 6.6,
            "n_rattlers": 10 + seed,
            "ws_mean": 0.56,
            "ws_theory": 0.52,
        }
        if analysis
        else None
    )
    return {
        "kind": kind,
        "n": 2000,
        "seed": seed,
        "mu": mu,
        "status": status,
        "converged": converged,
        "wall_s": 10.0 * seed,
        "analysis": a,
    }


def test_mean_and_standard_error_over_seeds():
    phis, zs = [0.566, 0.567, 0.569], [4.11, 4.12, 4.13]
    rows = [_row("rlp", s + 1, 1.0, p, z) for s, (p, z) in enumerate(zip(phis, zs, strict=True))]
    rows += [
        _row("ls", 1, None, 0.64, 5.6),
        _row("rlp", 4, 1.0, 0.1, 1.0, status="failed"),
        _row("rlp", 5, 1.0, 0.2, 2.0, analysis=False),
    ]
    (entry,) = seed_summary(rows)
    assert entry["seeds"] == [1, 2, 3] and entry["converged"] == 3 and entry["mu"] == "1"
    np.testing.assert_allclose(entry["phi"], np.mean(phis), rtol=1e-15)
    np.testing.assert_allclose(entry["phi_se"], np.std(phis, ddof=1) / math.sqrt(3), rtol=1e-12)
    z_theory = [z / (z + TWO_SQRT3) for z in zs]
    np.testing.assert_allclose(entry["phi_theory_Z"], np.mean(z_theory), rtol=1e-15)
    np.testing.assert_allclose(entry["ws_ratio"], 0.56 / 0.52, rtol=1e-15)


def test_groups_sorted_with_infinity_last_and_single_seed_has_no_error():
    rows = [_row("rcp", 1, "inf", 0.64, 4.1), _row("rcp", 1, 0.1, 0.64, 5.2), _row("rcp", 1, 0.0, 0.64, 6.0)]
    summary = seed_summary(rows)
    assert [e["mu"] for e in summary] == ["0", "0.1", "inf"]
    assert math.isnan(summary[0]["phi_se"])
    table = markdown(summary)
    assert "| 2000 | RCP | ∞ | 1 (1) | 0.6400 |" in table
    assert "±" not in table.splitlines()[2]


@pytest.mark.parametrize(
    "values, expected", [([], (math.nan, math.nan)), ([None, 2.0], (2.0, math.nan)), ([1.0, 3.0], (2.0, 1.0))]
)
def test_mean_se_edge_cases(values, expected):
    np.testing.assert_equal(mean_se(values), expected)
