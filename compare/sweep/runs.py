"""One run of a sweep on a Dask worker: make its packing, analyse it, write its file.

The work of a run is an injectable *runner* ``runner(spec: RunSpec) -> Packing``;
the default :func:`pipeline_runner` is the real pipeline
(``hardpack.generate`` → ``relax.run``), followed by ``compare.analyze`` for
the index row.  With ``[generator] packing`` the LS run copies that file
(:func:`copy_packing`) instead of calling the runner.  :func:`execute_run` is
the Dask task: it writes the file atomically with the sweep provenance and
returns the run's index row; a task that finds its own finished file (a retry
after its worker died just after writing) returns at once.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import inspect
import os
import socket
import time
import warnings
from collections.abc import Callable

from .config import DEFAULT_RUNNER
from .index import inspect_run, json_clean, mu_json, row_from_info, run_path
from .plan import RunSpec, file_hash


def pipeline_runner(spec: RunSpec, checkpoint=None):
    """The real pipeline for one run.

    ``ls``: ``hardpack.generate(n, seed, **[generator])``, a jammed LS packing.
    ``rcp``: the LS packing of (N, seed) relaxed at friction μ with the RCP scene.
    ``rlp``: the RLP scene's own dilute random start with this run's N and seed,
    compressed at friction μ.

    Parameters
    ----------
    spec : RunSpec
    checkpoint : path, optional
        The run's checkpoint file.  If it exists the run continues from it (bit for bit as
        the uninterrupted run; both stages check that it belongs to this run); else it is
        written as the run goes, on the stage's own schedule, so that a sweep stopped in the
        middle of an hour-long run loses at most the last interval of it.

    Returns
    -------
    hardpack.Packing
    """
    import hardpack

    ck = {} if checkpoint is None else {"checkpoint": checkpoint, "resume": os.path.exists(checkpoint)}
    if spec.kind == "ls":
        return hardpack.generate(n=spec.n, seed=spec.seed, progress=False, **ck, **spec.options)
    import relax

    scene = relax.Scene.from_toml(spec.scene)
    if spec.kind == "rcp":
        scene = scene.with_input(spec.input("ls"))
        packing = hardpack.read(spec.input("ls"))
    else:
        # Adapter: the RLP scene declares its own random start (n, phi, seed); the sweep sets N and seed.
        if scene.phi_init is None:
            raise ValueError(
                f"{spec.scene}: input.phi: an RLP scene used by a sweep needs a random start "
                "(input.phi, the initial packing fraction); the sweep sets input.n and input.seed"
            )
        scene = dataclasses.replace(scene, n=spec.n, seed=spec.seed, input_packing=None)
        packing = None
    return relax.run(scene, packing, mu=spec.mu_value, progress=False, **ck, **spec.options)


def checkpoint_path(outdir, spec: RunSpec) -> str:
    """``<outdir>/checkpoints/<id>-<key>.ck``: a run's checkpoint (the key in the name, so that
    a run whose inputs changed never meets the checkpoint of its former self)."""
    return os.path.join(str(outdir), "checkpoints", f"{spec.id}-{spec.key}.ck")


def _accepts_checkpoint(runner: Callable) -> bool:
    try:
        return "checkpoint" in inspect.signature(runner).parameters
    except (TypeError, ValueError):
        return False


def _run_with_checkpoint(runner: Callable, spec: RunSpec, outdir) -> object:
    """Call ``runner(spec, checkpoint=...)``; a checkpoint it cannot resume from (written by
    another coordinon version, or damaged) is set aside as ``.stale`` and the run starts afresh."""
    ck = checkpoint_path(outdir, spec)
    os.makedirs(os.path.dirname(ck), exist_ok=True)
    try:
        packing = runner(spec, checkpoint=ck)
    except (ValueError, OSError, KeyError) as exc:
        if not os.path.exists(ck):
            raise
        os.replace(ck, ck + ".stale")
        warnings.warn(
            f"run {spec.id}: could not resume from {ck} ({type(exc).__name__}: {exc}); "
            f"kept it as {ck}.stale and started the run afresh",
            RuntimeWarning,
            stacklevel=2,
        )
        packing = runner(spec, checkpoint=ck)
    return packing


def copy_packing(spec: RunSpec):
    """The LS packing of a sweep with ``[generator] packing``: the shipped file, read and checked.

    Runs on the worker instead of the runner; :func:`execute_run` then writes
    the packing (atomically, :meth:`hardpack.Packing.write`) as the run's
    output file, with the sweep provenance.

    Parameters
    ----------
    spec : RunSpec
        An ``ls`` run with ``source`` set.

    Returns
    -------
    hardpack.Packing
        The file's packing; ``info`` gains ``sweep_copied_from`` (the file's path)
        and ``sweep_copied_sha256`` (its content hash, as in the run key).

    Raises
    ------
    ValueError
        The file holds another number of particles than the sweep's N, or its
        content changed after the sweep was started (the run key would be stale).
    """
    import hardpack

    digest = file_hash(spec.source)
    if digest is None:
        raise FileNotFoundError(
            f"[generator] packing: {spec.source!r} does not exist (any more) on worker "
            f"{socket.gethostname()}; the file must be on a file system every worker reads"
        )
    if spec.source_hash is not None and digest != spec.source_hash:
        raise ValueError(
            f"[generator] packing: {spec.source!r} changed after the sweep was started "
            f"(content hash {digest}, expected {spec.source_hash}); start the sweep again"
        )
    packing = hardpack.read(spec.source)
    if packing.n != spec.n:
        raise ValueError(
            f"[generator] packing: the file {spec.source!r} has N={packing.n} particles but the "
            f"sweep asks for N={spec.n} ([sweep] n); set n = [{packing.n}], or give a packing "
            f"file of N={spec.n}"
        )
    packing.info.update({"sweep_copied_from": str(spec.source), "sweep_copied_sha256": digest})
    return packing


def runner_name(runner: Callable) -> str:
    """``"module:function"`` of a runner, as the run keys record it.

    :func:`pipeline_runner` is recorded as :data:`~compare.sweep.config.DEFAULT_RUNNER`
    (``compare.sweep:pipeline_runner``, its name before the sweep became a subpackage), so
    run keys, and resuming sweep folders written before, do not depend on where it lives.
    """
    if runner is pipeline_runner:
        return DEFAULT_RUNNER
    return f"{runner.__module__}:{runner.__qualname__}"


def default_analyzer(packing, **options) -> dict:
    """``compare.analyze.analyze(packing, progress=False, **options)``: the index row of a run."""
    from compare.analyze import analyze

    options.setdefault("progress", False)
    # the cluster runs one analysis per worker at a time: the worker's numba pool ([dask]
    # cores_per_worker, 1 by default) unless the sweep file's [analysis] options say otherwise
    import numba

    options.setdefault("threads", int(numba.config.NUMBA_NUM_THREADS))
    return analyze(packing, **options)


# --------------------------------------------------------------- the task
def execute_run(
    spec: RunSpec,
    runner: Callable,
    analyzer: Callable | None,
    analysis_options: dict,
    outdir: str,
    *,
    event_topic: str | None = None,
) -> dict:
    """Make one run's packing file (runs on a Dask worker).

    The files of the runs it depends on (``spec.inputs``) must exist.  An LS
    run with ``spec.source`` (``[generator] packing``) does not call ``runner``:
    :func:`copy_packing` reads and checks that file instead.  With
    ``event_topic``, a "start" event ``{"id", "worker", "pid", "time", "resumed_s"}`` is logged
    to the scheduler under that topic (the client counts running runs and attempts).
    A run whose finished file is already there returns its row without work.

    Returns
    -------
    dict
        The index row of the run.
    """
    path = run_path(outdir, spec)
    state, info = inspect_run(path, spec)
    if state == "done":  # a retry after the worker died between writing and reporting
        row = row_from_info(spec, info, outdir)
        row["resumed"] = True
        return row
    if event_topic is not None:
        from hardpack.checkpoint import checkpoint_wall_s

        # the time a checkpoint had run already, so that the ETA counts it as spent
        resumed = checkpoint_wall_s(checkpoint_path(outdir, spec)) if _accepts_checkpoint(runner) else 0.0
        _log_start(event_topic, spec.id, resumed)
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    if spec.kind == "ls" and spec.source is not None:
        runner = copy_packing  # [generator] packing: the shipped file, not a generated one
    if _accepts_checkpoint(runner):
        packing = _run_with_checkpoint(runner, spec, outdir)
    else:
        packing = runner(spec)
    t_run = time.perf_counter() - t0
    from hardpack import Packing

    if not isinstance(packing, Packing):
        raise TypeError(
            f"runner {getattr(runner, '__qualname__', runner)!r} returned "
            f"{type(packing).__name__} for run {spec.id}; it must return a hardpack.Packing"
        )
    analysis = {}
    if analyzer is not None:
        try:
            analysis = json_clean(analyzer(packing, **dict(analysis_options)))
        except Exception as exc:
            raise RuntimeError(f"analysis of run {spec.id} failed: {type(exc).__name__}: {exc}") from exc
    wall = time.perf_counter() - t0
    # a run resumed from its checkpoint: the runner's total (LS and relax keep it across resumes)
    # beyond this invocation's share is the time the checkpoint had run already
    # (not for a copied LS file: its wall_time_s is that of the code that made it)
    total = packing.info.get("wall_time_s")
    resumable = isinstance(total, (int, float)) and runner is not copy_packing
    before = max(0.0, float(total) - t_run) if resumable else 0.0
    packing.info.update(
        {
            "sweep_id": spec.id,
            "sweep_key": spec.key,
            "sweep_kind": spec.kind,
            "sweep_n": spec.n,
            "sweep_seed": spec.seed,
            "sweep_mu": mu_json(spec.mu),
            "sweep_mu_value": spec.mu_value,
            "sweep_started": started,
            "sweep_finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "sweep_wall_s": wall + before,
            "sweep_resumed_wall_s": before,
            "sweep_worker": f"{socket.gethostname()}:{os.getpid()}",
            "sweep_analysis": analysis,
            "sweep_status": "done",
        }
    )
    packing.write(path)
    ck = checkpoint_path(outdir, spec)
    if os.path.exists(ck):  # an unconverged relaxation keeps its checkpoint; the run is finished now
        os.remove(ck)
    return row_from_info(spec, packing.info, outdir)


def _log_start(topic: str, run_id: str, resumed_s: float = 0.0) -> None:
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):  # not on a Dask worker (e.g. called directly)
        return
    worker.log_event(
        topic,
        {
            "id": run_id,
            "event": "start",
            "worker": worker.address,
            "pid": os.getpid(),
            "time": time.time(),
            "resumed_s": float(resumed_s),
        },
    )
