"""`coordinon relax` and `python -m relax`: arguments, output names, exit status."""

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from hardpack import read
from relax.cli import output_name, parse_mu_list
from relax.scene import Scene

ROOT = Path(__file__).resolve().parents[2]
LS = ROOT / "data_small" / "ls_n1000_s1.h5"


def test_mu_list():
    assert parse_mu_list("0,0.001, 1") == [0.0, 0.001, 1.0]
    for bad in ("-1", "x", "inf"):
        with pytest.raises(argparse.ArgumentTypeError, match="--mu"):
            parse_mu_list(bad)


def test_output_name_pattern():
    s = Scene.from_toml(ROOT / "scenes" / "rcp-line.toml")
    assert output_name(s, 0.001, "d") == Path("d/rcp-line_mu0.001.h5")
    assert output_name(s, 10.0) == Path("rcp-line_mu10.h5")


def _coordinon_relax(*args):
    """``coordinon relax scenes/rcp-line.toml ARGS`` through the installed entry point, output captured."""
    exe = Path(sys.executable).parent / "coordinon"
    return subprocess.run(
        [str(exe), "relax", str(ROOT / "scenes" / "rcp-line.toml"), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_series_and_exit_status(tmp_path):
    r = _coordinon_relax("--mu", "0.5", "--input", LS, "-o", tmp_path / "a.h5", "--max-steps", "50", "-q")
    assert r.returncode == 3, r.stderr  # not converged in 50 steps: says so
    assert "did NOT reach static equilibrium" in r.stderr
    assert read(tmp_path / "a.h5").info["converged"] is False
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "relax",
            str(ROOT / "scenes" / "rcp-line.toml"),
            "--mu",
            "0.5,2",
            "--outdir",
            str(tmp_path),
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    for mu in ("0.5", "2"):
        p = read(tmp_path / f"rcp-line_mu{mu}.h5")
        assert p.info["converged"] and p.contacts_attrs["mu"] == float(mu)
    r = subprocess.run(
        [sys.executable, "-m", "relax", str(ROOT / "scenes" / "rcp-line.toml"), "--mu", "-1"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2 and "--mu" in r.stderr


def test_threads_option(tmp_path):
    r = _coordinon_relax(
        "--mu", "0.5", "--input", LS, "-o", tmp_path / "a.h5", "--max-steps", "200", "--threads", "2", "-q"
    )
    assert r.returncode == 3, r.stderr
    from relax._threads import numba_pool

    info = read(tmp_path / "a.h5").info
    assert info["threads"] == min(2, numba_pool())
    if numba_pool() > 1:  # a number given: every step on that many threads, and the summary says so
        assert info["steps_multithreaded"] == info["steps"] == 200
        assert "threads=2 (100% of steps)" in r.stdout
    r = _coordinon_relax("--threads", "0")
    assert r.returncode == 2 and "--threads" in r.stderr


def _relax(*args, timeout=600):
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "relax",
            str(ROOT / "scenes" / "rcp-line.toml"),
            "--mu",
            "0.1",
            "--input",
            str(ROOT / "data_small" / "ls_n300_s1.h5"),
            "-q",
            *map(str, args),
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )


def test_unwritable_outputs_fail_before_work(tmp_path):
    """An output that is a folder, an output or checkpoint in a 'folder' that is a file, a missing
    folder: rc 2 at once, the path named, no traceback, no work done (root ignores permission bits,
    so these cases do not rely on them).  Before the fix the run went first, then a traceback."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    (tmp_path / "adir.h5").mkdir()
    cases = [
        (["-o", tmp_path / "adir.h5"], "adir.h5' is a folder"),
        (["-o", afile / "out.h5"], "afile' is a file, not a folder"),
        (["-o", tmp_path / "ok.h5", "--checkpoint", afile / "c.ckpt.h5"], "--checkpoint"),
        (["-o", tmp_path / "ok.h5", "--checkpoint", tmp_path / "adir.h5"], "--checkpoint"),
        (["-o", tmp_path / "missing" / "out.h5"], "does not exist"),
    ]
    for args, text in cases:
        r = _relax(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert text in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "ok.h5").exists()


def test_resume_without_a_checkpoint_refuses(tmp_path):
    """Before the fix `--resume` silently started afresh when there was no checkpoint."""
    r = _relax("-o", tmp_path / "r.h5", "--resume")
    assert r.returncode == 2 and "no checkpoint" in r.stderr and "without --resume" in r.stderr, r.stderr
    assert not (tmp_path / "r.h5").exists()


def test_resume_with_only_an_old_npz_checkpoint_says_so(tmp_path):
    """The default checkpoint is <output>.ckpt.h5 (the shared HDF5 layout); an <output>.ckpt.npz
    left by an older coordinon is named as such, not silently ignored or read."""
    out = tmp_path / "r.h5"
    (tmp_path / "r.h5.ckpt.npz").write_bytes(b"PK\x03\x04 old numpy checkpoint")
    r = _relax("-o", out, "--resume")
    assert r.returncode == 2 and "r.h5.ckpt.h5" in r.stderr and "r.h5.ckpt.npz" in r.stderr, r.stderr
    assert "older coordinon version" in r.stderr and "without --resume" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
