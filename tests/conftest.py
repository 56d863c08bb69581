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
