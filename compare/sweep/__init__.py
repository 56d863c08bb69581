"""Sweeps: the pipeline over N, seeds, protocols and μ, every run one Dask task (docs/sweeps.md).

A sweep file expands into runs; each run is one Dask task that makes one packing
file under ``<output>/packings/<id>.h5`` (written atomically) and returns one row
of the sweep index ``<output>/index.jsonl``, which only the client rewrites
(atomically, after every finished run).  RCP runs depend on the shared LS packing
of their (N, seed), itself a task.  A run is *finished* when its file carries
``sweep_status = "done"`` and the run's ``sweep_key``; ``resume=True`` skips
finished runs and redoes missing or broken ones.

Modules, in the order the data flows:

=========================  ==================================================================
:mod:`.config`             the sweep file: parsed and validated (:class:`SweepConfig`)
:mod:`.plan`               its runs (:class:`RunSpec`, :func:`expand_runs`) and their keys
:mod:`.index`              the output folder: index rows, file states, resume, lock
:mod:`.runs`               one run on a worker: runner (generate / relax), analysis, file
:mod:`.cluster`            the Dask client (LocalCluster or a scheduler), submit and collect
:mod:`.progress`           progress lines and the ETA
:mod:`.report`             the report, from the workers' analysis rows in the index
:mod:`.engine`             :func:`run_sweep`, which ties them together
:mod:`.merge`              :func:`merge_sweeps`: the finished runs of several folders in one index
:mod:`.cli`                ``coordinon sweep``
=========================  ==================================================================

Everything listed in ``__all__`` is importable from ``compare.sweep`` itself.  Importing
this package loads no Dask, numba or stage code (``coordinon`` starts fast); they load
when a sweep runs.
"""

from .cluster import WORKER_ENV
from .config import (
    DEFAULT_MU_INF,
    DEFAULT_RUNNER,
    KINDS,
    PROTOCOLS,
    SweepConfig,
    SweepFileError,
    load_sweep,
    mu_label,
    parse_sweep,
    resolve_runner,
)
from .engine import SweepResult, run_sweep
from .index import (
    INDEX_COLUMNS,
    INDEX_NAME,
    LOCK_NAME,
    PACKINGS_DIR,
    SUMMARY_NAME,
    inspect_run,
    read_index,
    run_path,
    write_index,
)
from .merge import MergeResult, merge_sweeps
from .plan import RunSpec, expand_runs, select_runs
from .runs import copy_packing, default_analyzer, execute_run, pipeline_runner

__all__ = [
    "DEFAULT_MU_INF",
    "DEFAULT_RUNNER",
    "INDEX_COLUMNS",
    "INDEX_NAME",
    "KINDS",
    "LOCK_NAME",
    "MergeResult",
    "PACKINGS_DIR",
    "PROTOCOLS",
    "SUMMARY_NAME",
    "WORKER_ENV",
    "RunSpec",
    "SweepConfig",
    "SweepFileError",
    "SweepResult",
    "copy_packing",
    "default_analyzer",
    "execute_run",
    "expand_runs",
    "inspect_run",
    "load_sweep",
    "merge_sweeps",
    "mu_label",
    "parse_sweep",
    "pipeline_runner",
    "read_index",
    "resolve_runner",
    "run_path",
    "run_sweep",
    "select_runs",
    "write_index",
]
