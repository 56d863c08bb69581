"""The built wheel works outside the checkout: built-in scenes, sweeps and packings travel with it.

The wheel is built from this repository and installed into a fresh virtual environment in a temporary
folder; every command then runs in another temporary folder, so nothing of the checkout can be found
by a relative path.  The environment gets coordinon only from the wheel (asserted); its third-party
dependencies (numpy, numba, h5py, ...) come from the test environment through a ``.pth`` file, so the
test needs no network and no second copy of them.
"""

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, cwd, env, timeout=600):
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))} -> {res.returncode}\n{res.stdout}\n{res.stderr}"
    return res


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    pytest.importorskip("setuptools", minversion="77")
    base = tmp_path_factory.mktemp("wheel")
    # build from a copy of the source without build outputs: setuptools' build/ folder in a
    # checkout can hold modules that no longer exist, which would travel into the wheel
    src = base / "src"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", "out", "runs", ".pytest_cache"
        ),
    )
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(base / "dist"),
            str(src),
        ],
        cwd=base,
        env=os.environ.copy(),
    )
    (wheel,) = (base / "dist").glob("coordinon-*.whl")
    venv = base / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=base, env=os.environ.copy())
    py = venv / "bin" / "python"
    _run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", str(wheel)],
        cwd=base,
        env=os.environ.copy(),
    )
    purelib = Path(
        subprocess.check_output(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
    (purelib / "_test_deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["NUMBA_CACHE_DIR"] = str(base / "numba-cache")
    work = base / "work"
    work.mkdir()
    return venv, work, env, purelib


def test_wheel_runs_outside_the_checkout(wheel_env):
    venv, work, env, purelib = wheel_env
    py, cmd = str(venv / "bin" / "python"), str(venv / "bin" / "coordinon")
    where = _run(
        [
            py,
            "-c",
            "import hardpack, relax, compare, hardpack.builtin as b; "
            "print(hardpack.__file__, relax.__file__, compare.__file__, b.folder('scene'))",
        ],
        cwd=work,
        env=env,
    ).stdout.split()
    for path in where:  # coordinon comes from the wheel, not from the checkout
        assert Path(path).is_relative_to(purelib), where
    scenes = _run([cmd, "scenes"], cwd=work, env=env)
    listing = scenes.stdout
    assert "unavailable" not in scenes.stderr, scenes.stderr  # every subcommand's plug-in is in the wheel
    # the sweep is a subpackage (compare.sweep, listed in [tool.setuptools] packages): its command loads
    assert "--resume" in _run([cmd, "sweep", "--help"], cwd=work, env=env).stdout
    _run(
        [py, "-c", "from compare.sweep import run_sweep, pipeline_runner; import compare.sweep.cli"], cwd=work, env=env
    )
    for name in ("rcp-line", "rlp-line", "settle", "smoke", "paper", "ls_n300_s1"):
        assert f"  {name} " in listing

    _run([cmd, "generate", "--n", "50", "--seed", "1", "--quiet", "-o", "g.h5"], cwd=work, env=env)
    relax = _run(
        [cmd, "relax", "rcp-line", "--mu", "0", "--input", "ls_n300_s1", "-q", "-o", "r.h5"], cwd=work, env=env
    )
    assert "converged=True" in relax.stdout
    gen = json.loads(_run([cmd, "info", "g.h5", "--json"], cwd=work, env=env).stdout)
    # a hard-sphere LS jam of 50 spheres stops near random close packing at the default stop pressure
    assert gen["N"] == 50 and gen["reduced_pressure"] >= 1e12 and 0.58 < gen["phi"] < 0.66
    row = json.loads(
        _run([cmd, "analyze", "r.h5", "--json", "--quiet", "--directions", "50"], cwd=work, env=env).stdout
    )
    assert row["N"] == 300 and row["Z_source"] == "forces" and row["warnings"] == []
    # frictionless jammed spheres: isostatic Z = 2d = 6 plus the finite-size excess of a small packing
    assert 6.0 <= row["Z"] < 6.3
