"""The ``coordinon`` command's own subcommands (info, export) and its dispatch."""

import json
import subprocess
import sys

import numpy as np
from helpers import fcc

import hardpack
from hardpack import Packing
from hardpack.cli import main


def _fcc(cells=4):
    """Touching unit spheres (radius 0.5) on the FCC lattice, as a generated file would hold them."""
    return fcc(cells, np.sqrt(2.0), info={"seed": 0, "stop_reason": "test"})


def test_info_reports_phi_and_contacts(tmp_path, capsys):
    path = tmp_path / "fcc.h5"
    _fcc().write(path)
    assert main(["info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["N"] == 256
    assert abs(d["phi"] - np.pi / (3 * np.sqrt(2))) < 1e-12  # FCC close packing, 0.74048
    assert abs(d["Z_gap1e-9"] - 12.0) < 1e-12  # every sphere touches 12
    assert d["rattlers_gap1e-9"] == 0


def test_export_lammps_and_extxyz(tmp_path, capsys):
    src = tmp_path / "fcc.h5"
    _fcc().write(src)
    assert main(["export", str(src), "-o", str(tmp_path / "fcc.data")]) == 0
    assert (tmp_path / "fcc.data").read_text().count("\n") > 256
    assert main(["export", str(src), "-o", str(tmp_path / "fcc.extxyz")]) == 0
    assert hardpack.read(tmp_path / "fcc.extxyz").n == 256


def test_errors_are_messages_not_tracebacks(tmp_path, capsys):
    assert main(["info", str(tmp_path / "missing.h5")]) == 2
    assert "no such packing file" in capsys.readouterr().err
    src = tmp_path / "fcc.h5"
    _fcc().write(src)
    assert main(["export", str(src), "-o", str(tmp_path / "x.pdb")]) == 2
    assert "unknown suffix '.pdb'" in capsys.readouterr().err


def test_python_m_hardpack_is_the_same_command(tmp_path):
    src = tmp_path / "fcc.h5"
    _fcc().write(src)
    out = subprocess.run([sys.executable, "-m", "hardpack", "info", str(src)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "phi" in out.stdout and "256" in out.stdout


def test_info_into_a_closed_pipe_exits_quietly(tmp_path):
    """`coordinon info ... | head -1`: the reader closes the pipe; no BrokenPipeError traceback."""
    src = tmp_path / "fcc.h5"
    _fcc().write(src)
    p = subprocess.Popen(
        [sys.executable, "-m", "hardpack", "info", *[str(src)] * 100], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    p.stdout.readline()
    p.stdout.close()  # what `head -1` does after its line
    err = p.stderr.read().decode()
    p.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert p.returncode == 141  # 128 + SIGPIPE, as for cat or grep


def test_export_refuses_overlapping_input_and_unwritable_output(tmp_path, capsys):
    pk = _fcc()
    pos = pk.positions.copy()
    pos[1] = pos[0] + [0.3, 0.0, 0.0]  # centres 0.3 apart, diameters 1: 70 % overlap
    src = tmp_path / "over.h5"
    Packing(pos, pk.radii, pk.box).write(src)
    assert main(["export", str(src), "-o", str(tmp_path / "over.data")]) == 2
    err = capsys.readouterr().err
    assert str(src) in err and "spheres 0 and 1 overlap by 0.7 of the smaller diameter" in err
    assert not (tmp_path / "over.data").exists()
    good = tmp_path / "fcc.h5"
    pk.write(good)
    (tmp_path / "dir.data").mkdir()
    assert main(["export", str(good), "-o", str(tmp_path / "dir.data")]) == 2
    err = capsys.readouterr().err
    assert "--output" in err and "is a folder" in err and "Traceback" not in err
