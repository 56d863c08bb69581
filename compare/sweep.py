"""The sweep engine: every run of a μ-sweep as one Dask task, resumable and fault tolerant.

A sweep file (:mod:`compare.sweepfile`) expands into runs; each run is one Dask
task that makes one packing file under ``<output>/packings/<id>.h5`` (written
atomically) and returns one row of the sweep index ``<output>/index.jsonl``,
which only the client rewrites (atomically, after every finished run).  RCP
runs depend on the shared LS packing of their (N, seed), itself a task.

Idempotence and resumption
--------------------------
A run is *finished* when its file reads with :func:`hardpack.read` and its
provenance carries ``sweep_status = "done"`` and the run's ``sweep_key`` (a hash
of everything that determines the output).  ``resume=True`` skips finished
runs and redoes missing or broken ones; a task that finds its own finished
file (a retry after its worker died just after writing) returns at once.
A worker killed mid-run loses only that run: the scheduler reschedules it on
another worker (``distributed.scheduler.allowed-failures`` times) and
exceptions are retried ``retries`` times.

The work of a run is an injectable *runner* ``runner(spec: RunSpec) -> Packing``;
the default :func:`pipeline_runner` is the real pipeline
(``hardpack.generate`` → ``relax.run``), followed by ``compare.analyze`` for
the index row.  With ``[generator] packing`` the LS run copies that file
(:func:`copy_packing`) instead of calling the runner.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import json
import math
import os
import socket
import sys
import time
import traceback
import uuid
from pathlib import Path
from typing import Any, Callable

from hardpack.atomic import atomic_path

from .sweepfile import RunSpec, SweepConfig, expand_runs, load_sweep, mu_label, resolve_runner

INDEX_NAME = "index.jsonl"
SUMMARY_NAME = "sweep.json"
PACKINGS_DIR = "packings"
LOCK_NAME = ".sweep.lock"
#: Environment of the worker processes: one thread each for numba, OpenMP and BLAS.
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}

#: Columns of every index row (``analysis`` holds the compare.analyze row).
INDEX_COLUMNS = ("id", "kind", "protocol", "n", "seed", "mu", "mu_value", "status", "path", "depends_on",
                 "key", "converged", "wall_s", "started", "finished", "worker", "attempts", "resumed", "error",
                 "traceback", "analysis")


# ------------------------------------------------------------------ runners
def pipeline_runner(spec: RunSpec):
    """The real pipeline for one run.

    ``ls``: ``hardpack.generate(n, seed, **[generator])``, a jammed LS packing.
    ``rcp``: the LS packing of (N, seed) relaxed at friction μ with the RCP scene.
    ``rlp``: the RLP scene's own dilute random start with this run's N and seed,
    compressed at friction μ.

    Parameters
    ----------
    spec : RunSpec

    Returns
    -------
    hardpack.Packing
    """
    import hardpack

    if spec.kind == "ls":
        return hardpack.generate(n=spec.n, seed=spec.seed, progress=False, **spec.options)
    import relax

    scene = relax.Scene.from_toml(spec.scene)
    if spec.kind == "rcp":
        scene = scene.with_input(spec.input("ls"))
        packing = hardpack.read(spec.input("ls"))
    else:
        # Adapter: the RLP scene declares its own random start (n, phi, seed); the sweep sets N and seed.
        if scene.phi_init is None:
            raise ValueError(f"{spec.scene}: input.phi: an RLP scene used by a sweep needs a random start "
                             "(input.phi, the initial packing fraction); the sweep sets input.n and input.seed")
        scene = dataclasses.replace(scene, n=spec.n, seed=spec.seed, input_packing=None)
        packing = None
    return relax.run(scene, packing, mu=spec.mu_value, progress=False, **spec.options)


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

    from .sweepfile import _file_hash

    digest = _file_hash(spec.source)
    if digest is None:
        raise FileNotFoundError(f"[generator] packing: {spec.source!r} does not exist (any more) on worker "
                                f"{socket.gethostname()}; the file must be on a file system every worker reads")
    if spec.source_hash is not None and digest != spec.source_hash:
        raise ValueError(f"[generator] packing: {spec.source!r} changed after the sweep was started "
                         f"(content hash {digest}, expected {spec.source_hash}); start the sweep again")
    packing = hardpack.read(spec.source)
    if packing.n != spec.n:
        raise ValueError(f"[generator] packing: the file {spec.source!r} has N={packing.n} particles but the "
                         f"sweep asks for N={spec.n} ([sweep] n); set n = [{packing.n}], or give a packing "
                         f"file of N={spec.n}")
    packing.info.update({"sweep_copied_from": str(spec.source), "sweep_copied_sha256": digest})
    return packing


def default_analyzer(packing, **options) -> dict:
    """``compare.analyze.analyze(packing, progress=False, **options)``: the index row of a run."""
    from .analyze import analyze

    options.setdefault("progress", False)
    return analyze(packing, **options)


def _clean(value):
    """JSON-able scalars only: numpy scalars unwrapped, NaN/inf → None, arrays dropped."""
    import numpy as np

    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            c = _clean(v)
            if c is not _DROP:
                out[str(k)] = c
        return out
    if isinstance(value, (list, tuple)):
        items = [_clean(v) for v in value]
        return [v for v in items if v is not _DROP]
    if isinstance(value, np.ndarray):
        return _DROP
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Path):
        return str(value)
    return str(value)


_DROP = object()


# ------------------------------------------------------------ file states
def run_path(outdir, spec: RunSpec) -> Path:
    """``<outdir>/packings/<id>.h5``."""
    return Path(outdir) / PACKINGS_DIR / f"{spec.id}.h5"


def _mu_json(mu):
    if mu is None:
        return None
    return mu_label(mu) if math.isinf(mu) else float(mu)


def _base_row(spec: RunSpec, outdir) -> dict:
    return {"id": spec.id, "kind": spec.kind, "protocol": spec.protocol, "n": spec.n, "seed": spec.seed,
            "mu": _mu_json(spec.mu), "mu_value": spec.mu_value, "status": "pending",
            "path": str(run_path(outdir, spec).relative_to(outdir)), "depends_on": list(spec.depends),
            "key": spec.key, "converged": None, "wall_s": None, "started": None, "finished": None,
            "worker": None, "attempts": 0, "resumed": False, "error": None, "traceback": None, "analysis": None}


def _row_from_info(spec: RunSpec, info: dict, outdir) -> dict:
    row = _base_row(spec, outdir)
    converged = info.get("converged")
    if converged is not None:
        converged = bool(converged)
    row.update(converged=converged, wall_s=info.get("sweep_wall_s"), started=info.get("sweep_started"),
               finished=info.get("sweep_finished"), worker=info.get("sweep_worker"),
               analysis=_clean(info.get("sweep_analysis") or {}))
    row["status"] = "unconverged" if (converged is False and spec.kind != "ls") else "done"
    return row


def inspect_run(path, spec: RunSpec) -> tuple[str, Any]:
    """State of a run's output file.

    Returns
    -------
    ("missing", None)
        No file.
    ("done", info)
        A complete file of this run (``sweep_status == "done"``, same ``sweep_key``).
    ("broken", reason)
        A file that does not read, or is not marked finished: it will be redone.
    ("other", key)
        A complete file made with other settings (another ``sweep_key``).
    """
    import hardpack

    path = Path(path)
    if not path.exists():
        return "missing", None
    try:
        packing = hardpack.read(path)
    except Exception as exc:  # any unreadable file is redone, whatever the reason
        return "broken", f"{type(exc).__name__}: {exc}"
    info = packing.info
    if info.get("sweep_status") != "done" or info.get("sweep_id") != spec.id:
        return "broken", "not marked finished by the sweep (sweep_status != 'done')"
    if info.get("sweep_key") != spec.key:
        return "other", info.get("sweep_key")
    return "done", info


# --------------------------------------------------------------- the task
def execute_run(spec: RunSpec, runner: Callable, analyzer: Callable | None, analysis_options: dict,
                outdir: str, *, event_topic: str | None = None) -> dict:
    """Make one run's packing file (runs on a Dask worker).

    The files of the runs it depends on (``spec.inputs``) must exist.  An LS
    run with ``spec.source`` (``[generator] packing``) does not call ``runner``:
    :func:`copy_packing` reads and checks that file instead.  With
    ``event_topic``, a "start" event ``{"id", "worker", "pid", "time"}`` is logged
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
        row = _row_from_info(spec, info, outdir)
        row["resumed"] = True
        return row
    if event_topic is not None:
        _log_start(event_topic, spec.id)
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    if spec.kind == "ls" and spec.source is not None:
        runner = copy_packing  # [generator] packing: the shipped file, not a generated one
    packing = runner(spec)
    from hardpack import Packing

    if not isinstance(packing, Packing):
        raise TypeError(f"runner {getattr(runner, '__qualname__', runner)!r} returned "
                        f"{type(packing).__name__} for run {spec.id}; it must return a hardpack.Packing")
    analysis = {}
    if analyzer is not None:
        try:
            analysis = _clean(analyzer(packing, **dict(analysis_options)))
        except Exception as exc:
            raise RuntimeError(f"analysis of run {spec.id} failed: {type(exc).__name__}: {exc}") from exc
    wall = time.perf_counter() - t0
    packing.info.update({
        "sweep_id": spec.id, "sweep_key": spec.key, "sweep_kind": spec.kind, "sweep_n": spec.n,
        "sweep_seed": spec.seed, "sweep_mu": _mu_json(spec.mu), "sweep_mu_value": spec.mu_value,
        "sweep_started": started,
        "sweep_finished": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "sweep_wall_s": wall, "sweep_worker": f"{socket.gethostname()}:{os.getpid()}",
        "sweep_analysis": analysis, "sweep_status": "done",
    })
    packing.write(path)
    return _row_from_info(spec, packing.info, outdir)


def _log_start(topic: str, run_id: str) -> None:
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):  # not on a Dask worker (e.g. called directly)
        return
    worker.log_event(topic, {"id": run_id, "event": "start", "worker": worker.address, "pid": os.getpid(),
                             "time": time.time()})


# ------------------------------------------------------------- bookkeeping
@dataclasses.dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    outdir : Path
    rows : list of dict
        The index rows, in run order (columns :data:`INDEX_COLUMNS`).
    exit_status : int
        0 if every run finished (and converged, unless allowed) and the report
        was drawn; 1 otherwise.
    report : Path or None
        The report folder, if drawn.
    """

    outdir: Path
    rows: list
    exit_status: int
    report: Path | None = None
    report_error: str | None = None

    @property
    def failed(self) -> list:
        return [r for r in self.rows if r["status"] == "failed"]

    @property
    def done(self) -> list:
        return [r for r in self.rows if r["status"] in ("done", "unconverged")]

    @property
    def index_path(self) -> Path:
        return self.outdir / INDEX_NAME


def write_index(outdir, rows) -> Path:
    """Rewrite ``<outdir>/index.jsonl`` atomically (one JSON object per run)."""
    path = Path(outdir) / INDEX_NAME
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            for row in rows:
                fh.write(json.dumps(_clean(row), allow_nan=False) + "\n")
    return path


def read_index(outdir) -> list[dict]:
    """The rows of ``<outdir>/index.jsonl``."""
    path = Path(outdir) / INDEX_NAME
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _write_json(path, data) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(_clean(data), fh, indent=2)
            fh.write("\n")


@contextlib.contextmanager
def _lock(outdir: Path):
    import fcntl

    path = outdir / LOCK_NAME
    fh = open(path, "a+")
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise FileExistsError(f"another sweep is writing to {outdir} (lock {path}); "
                                  "wait for it to finish or choose another output folder with -o") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{socket.gethostname()}:{os.getpid()}\n")
        fh.flush()
        yield
    finally:
        with contextlib.suppress(OSError):
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
        fh.close()


def _clock(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class _Progress:
    """Whole-sweep progress lines on a stream, at most one every ``interval`` s (events always)."""

    def __init__(self, name: str, total: int, enabled: bool, stream=None, interval: float = 2.0):
        self.name, self.total, self.enabled = name, total, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def event(self, text: str) -> None:
        if self.enabled:
            print(f"sweep {self.name}: {text}", file=self.stream, flush=True)

    def status(self, done: int, reused: int, running: int, failed: int, workers: int | None,
               eta: float | None, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < self.interval):
            return
        self.last = now
        waiting = self.total - done - running - failed
        wk = f", {workers} workers" if workers is not None else ""
        print(f"sweep {self.name}: {done}/{self.total} done ({reused} reused), {running} running, "
              f"{failed} failed, {max(waiting, 0)} waiting{wk}; elapsed {_clock(now - self.t0)}, "
              f"ETA {_clock(eta)}", file=self.stream, flush=True)


def _eta(rows_by_id, waiting_specs, running: list, workers: int) -> float | None:
    """Remaining wall time, s.

    Per kind (ls/rcp/rlp) the mean wall time of the finished runs (reused ones
    included: their files record it); each waiting run costs that mean, each running one the mean less
    the time it has run already (not below 0); the sum is shared by the workers.
    ``running`` lists (spec, elapsed seconds) of the running runs.
    """
    walls: dict[str, list] = {}
    for row in rows_by_id.values():
        if row["status"] in ("done", "unconverged") and row["wall_s"]:
            walls.setdefault(row["kind"], []).append(row["wall_s"])
    if not walls:
        return None
    overall = sum(sum(v) for v in walls.values()) / sum(len(v) for v in walls.values())

    def mean(spec):
        w = walls.get(spec.kind)
        return (sum(w) / len(w)) if w else overall

    total = sum(mean(s) for s in waiting_specs)
    total += sum(max(mean(s) - elapsed, 0.0) for s, elapsed in running)
    return total / max(workers, 1)


def _error_text(future) -> tuple[str, str]:
    exc = future.exception()
    tb = future.traceback()
    text = f"{type(exc).__name__}: {exc}"
    tb_text = "".join(traceback.format_tb(tb)) if tb is not None else ""
    return text, tb_text


@contextlib.contextmanager
def _make_client(config: SweepConfig, scheduler: str | None, workers: int | None):
    import dask
    from distributed import Client, LocalCluster

    scheduler = scheduler or config.dask["scheduler"]
    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    import logging

    n_workers = workers or config.dask["workers"]
    settings = {"distributed.scheduler.allowed-failures": config.dask["allowed_failures"],
                # one task per worker thread at a time, so that "running" means running
                "distributed.scheduler.worker-saturation": 1.0}
    old_env = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)  # inherited by the spawned workers as well
    try:
        with dask.config.set(settings):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=config.dask["threads_per_worker"],
                                   processes=True, dashboard_address=":0", env=dict(WORKER_ENV),
                                   memory_limit=config.dask["memory_limit"], silence_logs=logging.CRITICAL)
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()
    finally:
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# ------------------------------------------------------------------ engine
def run_sweep(config: SweepConfig | str | os.PathLike, *, outdir=None, resume: bool = False,
              scheduler: str | None = None, workers: int | None = None, client=None,
              runner: Callable | None = None, analyzer: Callable | None | str = "default",
              report: bool | None = None, progress: bool = True, stream=None,
              interval: float = 2.0) -> SweepResult:
    """Run (or resume) a sweep on Dask.

    Parameters
    ----------
    config : SweepConfig or path of a sweep file
    outdir : path, optional
        Output folder (default ``config.output``).  Must be on a file system
        that every worker can reach.
    resume : bool
        Skip finished runs and redo missing or broken ones.  Without it, an
        output folder that already holds runs is an error (nothing is overwritten).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); default: the
        sweep file's ``[dask] scheduler`` or else a LocalCluster.
    workers : int, optional
        LocalCluster worker processes (default ``[dask] workers``).
    client : distributed.Client, optional
        Use this client (not closed here); overrides ``scheduler``/``workers``.
    runner : callable, optional
        ``runner(spec) -> Packing``; default the sweep file's ``runner``
        (:func:`pipeline_runner`).  Must be importable by the workers.
    analyzer : callable, None or "default"
        ``analyzer(packing, **options) -> dict`` for the index row; ``"default"``
        is ``compare.analyze`` (if ``[analysis] enabled``), None skips analysis.
    report : bool, optional
        Draw the report with ``compare.report`` at the end (default ``[analysis] report``).
    progress : bool
        Progress lines (every ``interval`` s) and one line per finished or failed run.
    stream : file, optional
        Where progress goes (default ``sys.stderr``).

    Returns
    -------
    SweepResult

    Raises
    ------
    FileExistsError
        The output folder holds runs and ``resume`` is False, or another sweep holds its lock.
    ValueError
        A finished file in the output folder was made with other settings.
    """
    if not isinstance(config, SweepConfig):
        config = load_sweep(config)
    if runner is None:
        runner = resolve_runner(config.runner)
    else:
        config = dataclasses.replace(config, runner=f"{runner.__module__}:{runner.__qualname__}")
    if analyzer == "default":
        analyzer = default_analyzer if config.analysis else None
    specs = expand_runs(config)
    outdir = Path(outdir if outdir is not None else config.output).resolve()
    (outdir / PACKINGS_DIR).mkdir(parents=True, exist_ok=True)
    prog = _Progress(config.name, len(specs), progress, stream, interval)

    with _lock(outdir):
        states = {s.id: inspect_run(run_path(outdir, s), s) for s in specs}
        present = [sid for sid, (st, _) in states.items() if st != "missing"]
        if present and not resume:
            raise FileExistsError(
                f"{outdir} already holds {len(present)} run file(s) of a sweep (e.g. {present[0]}); pass "
                "--resume (resume=True) to skip finished runs and redo broken ones, or choose another "
                "output folder with -o")
        other = [sid for sid, (st, _) in states.items() if st == "other"]
        if other:
            raise ValueError(
                f"{outdir}: {len(other)} finished run(s) were made with other settings than this sweep file "
                f"(e.g. {other[0]}: generator settings or packing file, scene, relax or analysis options, "
                "or runner differ); "
                "use a new output folder with -o, or delete those files to redo them")
        for stale in (outdir / PACKINGS_DIR).glob(".*.part"):  # temp files of workers killed mid-write
            with contextlib.suppress(OSError):
                stale.unlink()

        rows: dict[str, dict] = {}
        for s in specs:
            st, info = states[s.id]
            if st == "done":
                rows[s.id] = _row_from_info(s, info, outdir)
                rows[s.id]["resumed"] = True
            else:
                rows[s.id] = _base_row(s, outdir)
                if st == "broken":
                    prog.event(f"redoing {s.id}: its file is broken ({info})")
        started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        summary = {"name": config.name, "sweep_file": config.path, "config": config.to_dict(),
                   "started": started, "finished": None, "runs": len(specs)}
        _write_json(outdir / SUMMARY_NAME, summary)
        write_index(outdir, [rows[s.id] for s in specs])

        todo = [s for s in specs if rows[s.id]["status"] == "pending"]
        reused = len(specs) - len(todo)
        if reused:
            prog.event(f"{reused} of {len(specs)} runs already finished; {len(todo)} to do")
        if todo:
            if client is not None:
                _drive(config, specs, todo, rows, outdir, client, runner, analyzer, prog)
            else:
                with _make_client(config, scheduler, workers) as own:
                    _drive(config, specs, todo, rows, outdir, own, runner, analyzer, prog)

        ordered = [rows[s.id] for s in specs]
        write_index(outdir, ordered)
        failed = [r for r in ordered if r["status"] == "failed"]
        unconverged = [r for r in ordered if r["status"] == "unconverged"]
        n_done = sum(r["status"] in ("done", "unconverged") for r in ordered)
        prog.status(n_done, reused, 0, len(failed), None, 0.0, force=True)
        if failed:
            prog.event(f"{len(failed)} run(s) failed:")
        for r in failed:
            prog.event(f"  FAILED {r['id']}: {r['error']}")
        for r in unconverged:
            prog.event(f"unconverged {r['id']} (relax reported converged = False)"
                       + ("" if config.allow_unconverged else "; counts as a failure, set "
                          "[sweep] allow_unconverged = true to accept it"))

        report_dir, report_error = None, None
        if (config.report if report is None else report) and n_done:
            report_dir, report_error = _draw_report(outdir, ordered, prog, config.analysis_options)
        status = 0
        if failed or (unconverged and not config.allow_unconverged) or report_error:
            status = 1
        summary.update(finished=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                       done=n_done, failed=len(failed), unconverged=len(unconverged), reused=reused,
                       exit_status=status, report=None if report_dir is None else str(report_dir),
                       report_error=report_error)
        _write_json(outdir / SUMMARY_NAME, summary)
    return SweepResult(outdir=outdir, rows=ordered, exit_status=status, report=report_dir,
                       report_error=report_error)


def _drive(config, specs, todo, rows, outdir, client, runner, analyzer, prog) -> None:
    """Submit the runs to Dask and collect them, with progress, until all have ended.

    A run is submitted once the runs it depends on have finished (the client
    keeps the dependency graph: the tasks exchange files, not data, so every
    task is a root task that the scheduler may place on any worker).
    """
    from distributed import wait

    token = uuid.uuid4().hex[:8]
    topic = f"coordinon-sweep-{token}"
    paths = {x.id: str(run_path(outdir, x)) for x in specs}
    todo_ids = {x.id for x in todo}
    ended: dict[str, str] = {}          # id -> "finished" / "error" / ..., for runs of this invocation
    waiting = list(todo)                # not submitted yet
    pending: set = set()
    by_key: dict = {}
    n_workers = len(client.scheduler_info().get("workers", {})) or 1
    failed_ids: set = set()

    def submit_ready():
        still = []
        for s in waiting:
            deps = [d for d in s.depends if d in todo_ids]
            bad = [d for d in deps if d in ended and ended[d] != "finished"]
            if bad:
                text = f"dependency {bad[0]} failed: {rows[bad[0]]['error']}"
                rows[s.id].update(status="failed", error=text, traceback=None)
                ended[s.id] = "error"
                failed_ids.add(s.id)
                prog.event(f"FAILED {s.id}: {text}")
            elif all(d in ended for d in deps):
                spec = s.with_inputs(**{"ls": paths[d] for d in s.depends})
                fut = client.submit(execute_run, spec, runner, analyzer, config.analysis_options, str(outdir),
                                    event_topic=topic, key=f"{s.id}-{token}", pure=False,
                                    retries=config.dask["retries"])
                by_key[fut.key] = s
                pending.add(fut)
            else:
                still.append(s)
        waiting[:] = still

    try:
        submit_ready()
        while pending or waiting:
            if not pending:  # cannot happen: a waiting run's dependencies are all submitted or ended
                raise RuntimeError(f"sweep engine: runs {[x.id for x in waiting]} wait for runs never submitted")
            try:
                done, rest = wait(pending, timeout=prog.interval, return_when="FIRST_COMPLETED")
                rest = set(rest)
            except TimeoutError:  # nothing finished within one progress interval
                done, rest = set(), set(pending)
            pending.clear()
            pending.update(rest)
            starts = _starts(client, topic)
            for fut in done:
                s = by_key[fut.key]
                row = rows[s.id]
                attempts = len(starts.get(s.id, ()))
                ended[s.id] = fut.status
                if fut.status == "finished":
                    row.update(fut.result())
                    row["attempts"] = attempts
                    extra = ""
                    a = row.get("analysis") or {}
                    if isinstance(a.get("phi"), float):
                        extra = f", phi={a['phi']:.4f}" + (f" Z={a['Z']:.3f}" if isinstance(a.get("Z"), float) else "")
                    prog.event(f"{row['status']} {s.id} in {row['wall_s'] or 0:.1f} s on {row['worker']}"
                               + (f" (attempt {attempts})" if attempts > 1 else "") + extra)
                else:
                    text, tb = _error_text(fut) if fut.status == "error" else (f"task {fut.status}", "")
                    row.update(status="failed", error=text, traceback=tb, attempts=attempts)
                    failed_ids.add(s.id)
                    prog.event(f"FAILED {s.id}: {text}")
            if done:
                del done, fut  # release the results: a worker that dies later takes none with it
                submit_ready()
                write_index(outdir, [rows[x.id] for x in specs])
            running: dict = {}   # run id -> (spec, seconds since its latest start)
            try:
                workers_info = client.scheduler_info().get("workers", {})
                n_workers = len(workers_info) or n_workers
                threads = sum(w.get("nthreads", 1) for w in workers_info.values())
                now = time.time()
                for f in pending:
                    s = by_key[f.key]
                    if s.id in starts and starts[s.id][-1][0] in workers_info:
                        running[s.id] = (s, now - starts[s.id][-1][1])
                # a run waiting for its retry still has its last start on a live worker: keep the newest
                if len(running) > threads:
                    running = dict(sorted(running.items(), key=lambda kv: kv[1][1])[:threads])
            except (OSError, TimeoutError):  # a lost scheduler connection must not end the progress loop
                pass
            n_done = sum(r["status"] in ("done", "unconverged") for r in rows.values())
            reused = sum(1 for r in rows.values() if r["resumed"])
            left = [by_key[f.key] for f in pending if by_key[f.key].id not in running] + list(waiting)
            prog.status(n_done, reused, len(running), len(failed_ids), n_workers,
                        _eta(rows, left, list(running.values()), n_workers))
    except BaseException:
        for f in pending:
            f.cancel()
        write_index(outdir, [rows[x.id] for x in specs])
        raise


def _starts(client, topic) -> dict:
    """run id -> list of (worker address, start time), one per start of the run, in order."""
    out: dict[str, list] = {}
    try:
        events = client.get_events(topic)
    except Exception:
        return out
    for stamp, msg in events:
        if isinstance(msg, dict) and msg.get("event") == "start":
            out.setdefault(msg["id"], []).append((msg.get("worker"), float(msg.get("time", stamp))))
    return out


def _draw_report(outdir: Path, rows, prog, analysis_options: dict):
    """The compare report of the finished relaxations; (folder, None) or (None, error text)."""
    try:
        from compare.report import write_report
    except ImportError as exc:
        prog.event(f"report skipped: compare.report is not available ({exc})")
        return None, None
    paths = [outdir / r["path"] for r in rows if r["status"] in ("done", "unconverged") and r["kind"] != "ls"]
    if not paths:
        return None, None
    dest = outdir / "report"
    dest.mkdir(exist_ok=True)
    try:
        write_report(paths, dest, progress=prog.enabled, **analysis_options)
    except Exception as exc:
        text = f"{type(exc).__name__}: {exc}"
        prog.event(f"report FAILED: {text}")
        return None, text
    prog.event(f"report written to {dest}")
    return dest, None
