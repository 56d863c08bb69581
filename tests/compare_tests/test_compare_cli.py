"""compare.cli through the ``coordinon`` entry point (analyze, report, render)."""

import json
import subprocess
import sys

from helpers import fcc

from hardpack.cli import main


def fcc_file(tmp_path, n_cells=4):
    path = tmp_path / "fcc.h5"
    fcc(n_cells).write(path)
    return path


def test_analyze_json_and_table(tmp_path, capsys):
    path = fcc_file(tmp_path)
    assert main(["analyze", str(path), "--json", "--quiet"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    row = json.loads(line, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))  # strict JSON
    assert row["N"] == 256 and abs(row["Z"] - 12) < 1e-12
    assert row["X_estimate"] is None and row["k_gamma"] > 1e12  # Z = 12: outside the theory (nan → null)
    assert main(["analyze", str(path), str(path), "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("file") and len(out) == 5
    assert out[-1].startswith("contacts: relative gap <= 1e-06 (--contact-tol")  # the table says its tolerance
    assert main(["analyze", str(path), "--quiet", "--contact-tol", "1e-3"]) == 0
    assert "relative gap <= 0.001" in capsys.readouterr().out


def test_errors_exit_2(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "missing.h5"), "--quiet"]) == 2
    assert main(["analyze", str(fcc_file(tmp_path)), "--contact-tol", "-2", "--quiet"]) == 2
    assert "contact_tol" in capsys.readouterr().err
    assert main(["render", str(fcc_file(tmp_path)), "-o", str(tmp_path / "x.png"), "--forces"]) == 2


def test_render_and_report(tmp_path, capsys):
    path = fcc_file(tmp_path)
    assert main(["render", str(path), "-o", str(tmp_path / "s.png"), "--size", "64x48", "--color", "radius"]) == 0
    assert (tmp_path / "s.png").stat().st_size > 0
    assert main(["report", str(path), "-o", str(tmp_path / "rep"), "--no-snapshots", "--quiet"]) == 0
    assert (tmp_path / "rep" / "index.html").exists()


def test_module_entry_point():
    res = subprocess.run([sys.executable, "-m", "compare", "analyze", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "Δr" in res.stdout
