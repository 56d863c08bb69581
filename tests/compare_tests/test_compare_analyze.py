"""compare.analyze: one row per packing, on FCC, a relaxed synthetic packing and the reference packing."""

import json
import math

import numpy as np
import pytest
from helpers import fcc

from compare.analyze import ROW_KEYS, analyze, format_table
from hardpack import Packing, near_pairs
from hardpack.export import read_xyzd


def test_fcc_row():
    p = fcc(4)
    row = analyze(p, progress=False)
    assert set(ROW_KEYS) <= set(row)
    assert row["N"] == 256
    assert row["Z"] == pytest.approx(12) and row["Z_gz0"] == pytest.approx(12)
    assert row["n_rattlers"] == 0
    assert row["vvor_mean"] == pytest.approx(p.volume / p.n, rel=1e-9)
    assert row["ws_mean"] == pytest.approx(1 / p.packing_fraction - 1, rel=2e-3)
    assert row["ws_theory"] == pytest.approx(2 * math.sqrt(3) / row["z"])
    assert math.isnan(row["X_estimate"])  # Z = 12 > 6: outside the isostatic ensemble
    assert row["k_gamma"] > 1e12  # all cells equal: variance only from rounding
    json.dumps(row)  # JSON-serialisable


def test_reference_packing_row(validation_dir):
    p = read_xyzd(validation_dir / "packing-generation-n10000" / "packing.xyzd", diameter=1.0)
    row = analyze(p, progress=False)
    # facts of this packing: φ = N π/(6 L³); frictionless jammed → Z close to isostatic 6
    assert row["phi"] == pytest.approx(10000 * math.pi / 6 / 20.0823593086113**3, rel=1e-12)
    assert 5.9 < row["Z"] < 6.1
    assert row["Z_gz0"] < row["Z"]  # rattlers dilute g_z(0)
    assert row["z"] > row["Z"]  # Eq. (coord_low): Z ≤ z
    # direction-averaged w^s equals 1/φ − 1 exactly for equal spheres (volumes tile the box)
    assert row["ws_mean"] == pytest.approx(1 / row["phi"] - 1, rel=2e-3)
    assert row["vquad_rel_err"] < 2e-3
    assert 10 < row["k_gamma"] < 20  # Aste et al. report k ≈ 12 near RCP
    assert row["Z_source"] == "contact_tol" and row["mu"] is None


def test_relaxed_row_reads_info():
    p = fcc(4)
    i, j, gap, rij = near_pairs(p.positions, p.radii, p.box, 1e-9)
    fn = rij / np.linalg.norm(rij, axis=1)[:, None]
    fn[::4] = 0.0
    q = Packing(p.positions, p.radii, p.box, info={"mu": 0.3, "protocol": "rcp"}, contacts={"i": i, "j": j, "fn": fn})
    row, det = analyze(q, progress=False, details=True, force_tol=1e-12)
    assert row["Z_source"] == "forces" and row["mu"] == 0.3 and row["protocol"] == "rcp"
    assert row["Z"] < row["Z_gz0"] == pytest.approx(12)
    assert row["Z_minus_Z_gz0"] == pytest.approx(row["Z"] - 12)
    assert det["gz"].gz.shape == (601,)
    assert det["voronoi"].volumes.shape == (q.n,)


def test_bad_input_and_small_systems(rng):
    p = Packing([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5], [2, 2, 2], [1, 2, 3], [3, 1, 2]], 0.1, 5.0)
    with pytest.raises(ValueError, match="coincide"):
        analyze(p, progress=False)
    few = Packing(rng.uniform(0, 5, (3, 3)), 0.1, 5.0)
    from compare.analyze import NoContactsWarning

    with pytest.warns(NoContactsWarning, match="no two spheres are within the g_z range"):
        row = analyze(few, progress=False)
    assert row["N"] == 3 and row["vvor_mean"] == pytest.approx(125 / 3)
    # 4 spheres of diameter 0.6 in a box of 2, none overlapping (overlapping input is refused)
    tight = Packing([[0.2, 0.2, 0.2], [0.8, 0.2, 0.2], [0.2, 1.2, 1.2], [1.2, 1.2, 0.7]], 0.3, 2.0)
    with pytest.raises(ValueError, match="dr_max"):
        analyze(tight, progress=False)
    row = analyze(tight, progress=False, dr_max=0.3)
    assert math.isfinite(row["vvor_mean"])
    with pytest.raises(ValueError, match="dr"):
        analyze(fcc(4), dr=0.5, dr_max=0.4, progress=False)
    with pytest.raises(TypeError, match="packing"):
        analyze(42)


def test_format_table():
    row = analyze(fcc(4), progress=False)
    text = format_table([row, row])
    lines = text.splitlines()
    assert len(lines) == 4 and lines[0].split()[0] == "file"
    assert "X_estimate" in lines[0]


def test_progress_lines(capsys):
    analyze(fcc(4), progress=True)
    # fast analyses stay quiet (lines only every ~2 s); progress=False is always quiet
    analyze(fcc(4), progress=False)
    assert capsys.readouterr().err == ""


def test_parameters_checked_before_work():
    for kwargs, field in (
        ({"n_directions": 0}, "n_directions"),
        ({"min_contacts": -1}, "min_contacts"),
        ({"h_z": -1.0}, "h_z"),
        ({"contact_tol": -1.5}, "contact_tol"),
        ({"force_tol": -1.0}, "force_tol"),
    ):
        with pytest.raises(ValueError, match=field):
            analyze(fcc(4), progress=False, **kwargs)


def test_polydisperse_row(data_small, rng):
    # centre-Voronoi cells of unequal spheres can be smaller than the dodecahedron bound, so
    # the k-Gamma fit is not reported; w^s uses each particle's own V_g
    path = data_small / "ls_n1000_poly0.1_s3.h5"
    if path.exists():
        p = __import__("hardpack").read(path)
    else:  # the LS engineer's file is not there yet: a seeded random polydisperse configuration
        p = Packing(rng.uniform(0, 12, (1000, 3)), rng.uniform(0.2, 0.3, 1000), 12.0)
    row, det = analyze(p, progress=False, details=True)
    assert row["polydispersity"] > 0.05
    assert math.isnan(row["k_gamma"])
    vg = 4 / 3 * np.pi * p.radii**3
    assert row["ws_mean"] == pytest.approx(np.mean(det["voronoi"].volumes / vg) - 1, rel=3e-3)
    assert det["voronoi"].volumes.sum() == pytest.approx(p.volume, rel=1e-9)


def test_json_safe():
    from compare.analyze import json_safe

    out = json_safe({"a": float("nan"), "b": [math.inf, -math.inf, np.float64(2.5)], "c": {"d": np.int64(3)}})
    assert out == {"a": None, "b": ["inf", "-inf", 2.5], "c": {"d": 3}}
    json.dumps(out, allow_nan=False)


def test_no_contacts_warns_with_smallest_gap(tmp_path, capsys):
    # radii 1 % smaller than the contact radii (as in files whose stored diameter is not the contact
    # diameter): every relative gap is 1/0.99 - 1 = 0.0101, no contact at 1e-6, all spheres rattlers
    from compare.analyze import NoContactsWarning
    from compare.cli import register_analyze  # noqa: F401  (the command under test)
    from hardpack.cli import main

    p = fcc(4)
    shrunk = Packing(p.positions, p.radii * 0.99, p.box)
    with pytest.warns(
        NoContactsWarning,
        match=r"every sphere is a rattler.*smallest relative gap between two "
        r"spheres is 0\.0101.*--contact-tol 0\.011",
    ):
        row = analyze(shrunk, progress=False, n_directions=50)
    assert row["n_rattlers"] == 256 and math.isnan(row["Z"]) and len(row["warnings"]) == 1
    # the suggested tolerance makes the contacts count again: FCC, Z = 12, no warning
    assert analyze(shrunk, progress=False, n_directions=50, contact_tol=0.011)["warnings"] == []
    path = tmp_path / "shrunk.h5"
    shrunk.write(path)
    assert main(["analyze", str(path), "--quiet", "--directions", "50"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("coordinon analyze: warning: shrunk.h5: every sphere is a rattler")


def test_overlapping_spheres_are_refused_naming_the_pair(tmp_path):
    p = fcc(4)
    pos = p.positions.copy()
    d = 2 * p.radii[0]
    pos[1] = pos[0] + [0.3 * d, 0.0, 0.0]  # 70 % of a diameter inside sphere 0
    path = tmp_path / "over.h5"
    Packing(pos, p.radii, p.box).write(path)
    with pytest.raises(ValueError, match=r"over\.h5: spheres 0 and 1 overlap by 0\.7 of the smaller diameter"):
        analyze(path, progress=False)
    # relaxed-packing overlaps (here 1 % of a diameter, every contact) are accepted
    soft = Packing(p.positions, p.radii * 1.01, p.box)
    assert analyze(soft, progress=False)["Z_gz0"] == pytest.approx(12)


def test_nan_contact_force_is_an_error_naming_the_contact():
    p = fcc(4)
    i, j, gap, rij = near_pairs(p.positions, p.radii, p.box, 1e-9)
    fn = rij / np.linalg.norm(rij, axis=1)[:, None]
    fn[17] = np.nan  # before: dropped silently (NaN > tol is False)
    q = Packing(p.positions, p.radii, p.box, contacts={"i": i, "j": j, "fn": fn})
    with pytest.raises(
        ValueError,
        match=rf"contact 17 \(particles {i[17]} and {j[17]}\) has a non-finite "
        r"normal force .*1 such contact",
    ):
        analyze(q, progress=False)


def test_threads_do_not_change_the_row(data_small):
    # the parallel stages split work into fixed pieces: 1 and 2 threads give the same bits
    import numba

    p = __import__("hardpack").read(data_small / "ls_n2000_s2.h5")
    runs = [analyze(p, progress=False, details=True, threads=t) for t in (1, max(2, numba.config.NUMBA_NUM_THREADS))]
    (a, da), (b, db) = runs
    assert {k: v for k, v in a.items() if k != "timings"} == {k: v for k, v in b.items() if k != "timings"}
    assert np.array_equal(da["gz"].gz, db["gz"].gz)
    assert np.array_equal(da["voronoi"].volumes, db["voronoi"].volumes)
    assert np.array_equal(da["quadrature"].volumes, db["quadrature"].volumes)
    assert np.array_equal(da["coordination"].counts, db["coordination"].counts)
    assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS  # restored afterwards
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            analyze(p, progress=False, threads=bad)
