"""Machine description recorded in every benchmark JSON of the compare package."""

from __future__ import annotations

import os
import platform
import sys
import time


def machine() -> dict:
    import numba
    import numpy

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "loadavg_1_5_15": list(os.getloadavg()),
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def one_core() -> None:
    """Pin numba, BLAS and freud (TBB) to one thread for 'one core' timings."""
    for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    import freud

    freud.parallel.set_num_threads(1)
