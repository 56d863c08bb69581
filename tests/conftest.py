"""Shared fixtures.  Third-party reference data are vendored in tests/data/ (each folder with its
licence and a README naming the source); the tests read nothing outside the repository."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "tests" / "data"
DATA_SMALL = ROOT / "data_small"


@pytest.fixture
def rng():
    """A seeded generator: every random test input is reproducible."""
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def validation_dir():
    """``tests/data``: vendored third-party packings (see each folder's README.md)."""
    if not (VALIDATION / "packing-generation-n10000" / "packing.xyzd").is_file():
        pytest.fail(
            f"{VALIDATION}/packing-generation-n10000 is missing: it is part of the repository "
            "(git checkout the tests/data folder)"
        )
    return VALIDATION


@pytest.fixture(scope="session")
def data_small():
    return DATA_SMALL


@pytest.fixture
def sigint_handled():
    """SIGINT raises KeyboardInterrupt in this process and in the processes it starts, for the
    test's duration, even where pytest inherited an ignored SIGINT (a job started with ``&`` from a
    non-interactive shell, as a CI script may).  The relax driver, like Unix programs, leaves an
    ignored SIGINT ignored, so a test that sends one must not depend on how pytest was started."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)  # exec resets a handled signal
    yield
    signal.signal(signal.SIGINT, old)


def load_lammps():
    """Import the PyPI ``lammps`` module, preloading the MPICH library the wheel links to.

    ``pip install "lammps[mpi]"`` puts ``libmpi.so.12`` (from the ``mpich`` wheel) in
    ``<venv>/lib``, which is not on the loader path; loading it first with RTLD_GLOBAL lets
    ``liblammps.so`` resolve it.
    """
    import ctypes
    import sys

    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    import lammps

    return lammps


_LAMMPS_CHILD = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from conftest import load_lammps
job = json.load(open(sys.argv[2]))
lmp = load_lammps().lammps(cmdargs=job["cmdargs"])
try:
    lmp.commands_list(job["commands"])
    n = lmp.get_natoms()
    out = {name: np.array(lmp.numpy.extract_atom(name))[:n] for name in job["extract"]}
finally:
    lmp.close()
np.savez(sys.argv[3], natoms=n, **out)
"""


def lammps_run(commands, extract, tmp_path, cmdargs=("-log", "none", "-screen", "none", "-nocite")):
    """Run LAMMPS ``commands`` in a separate Python process; return natoms and per-atom arrays.

    LAMMPS is never loaded into the test process: liblammps, loaded ``RTLD_GLOBAL``, exports its
    own voro++, which shadows freud's for every later test (compare._freud_cells).  ``extract``
    names the per-atom arrays to return (``extract_atom`` names, e.g. "x", "v", "id"), cut to
    the first natoms rows.
    """
    import json
    import subprocess
    import sys

    job = tmp_path / "lammps_job.json"
    job.write_text(json.dumps({"commands": list(commands), "extract": list(extract), "cmdargs": list(cmdargs)}))
    out = tmp_path / "lammps_out.npz"
    run = subprocess.run(
        [sys.executable, "-c", _LAMMPS_CHILD, str(Path(__file__).resolve().parent), str(job), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, f"LAMMPS child failed ({run.returncode}): {run.stderr[-3000:]}"
    with np.load(out) as f:
        return {k: f[k] for k in f.files}
