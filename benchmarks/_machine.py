"""Machine description recorded in every benchmark JSON of the compare package."""

from __future__ import annotations

import os
import platform
import sys
import time


def cpu() -> dict:
    """The CPU model and the cache sizes of core 0 (Linux; empty where the system does not say).

    The project's machine is a VM that has run on more than one host type (docs/generator.md's
    numbers of 2026-12-13 name an Intel Xeon with 2 MB of L2 per core; on 2026-12-22 it was an AMD
    EPYC, family 25, with 512 KiB of L2 per core and a 32 MiB L3), and the LS kernel's cost per
    collision depends on where its data fit.
    """
    out = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "cpu family", "model") and key not in out:
                    out[key] = value.strip()
    except OSError:
        pass
    caches = {}
    base = "/sys/devices/system/cpu/cpu0/cache"
    for k in range(8):
        try:
            with open(f"{base}/index{k}/level") as fh:
                level = fh.read().strip()
            with open(f"{base}/index{k}/type") as fh:
                kind = fh.read().strip()
            with open(f"{base}/index{k}/size") as fh:
                size = fh.read().strip()
        except OSError:
            break
        caches[f"L{level}" + ("d" if kind == "Data" else "i" if kind == "Instruction" else "")] = size
    if caches:
        out["caches"] = caches
    return out


def machine() -> dict:
    import numba
    import numpy

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu": cpu(),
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
