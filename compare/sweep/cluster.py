"""The Dask side of a sweep: the client (LocalCluster or a scheduler) and the submit/collect loop.

Each run is one Dask task (:func:`compare.sweep.runs.execute_run`).  A worker
killed mid-run loses only that run: the scheduler reschedules it on another
worker (``distributed.scheduler.allowed-failures`` times) and exceptions are
retried ``retries`` times.  The client keeps the dependency graph (an RCP run is
submitted once its LS packing is finished): the tasks exchange files, not data.
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
import uuid

from .config import SweepConfig
from .index import run_path, write_index
from .progress import eta, run_line
from .runs import _accepts_checkpoint, checkpoint_path, execute_run
from .schedule import priorities

#: Environment of the worker processes: one thread each for numba, OpenMP and BLAS
#: (:func:`worker_env` gives numba ``[dask] cores_per_worker`` threads).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}


#: Dask's own monitoring in a LocalCluster, made quieter than its defaults (event-loop tick every
#: 20 ms, statistical profiler every 10 ms, system monitor every 500 ms with disk I/O, the nanny's
#: memory check every 100 ms).  A sweep's tasks are minutes to hours of numba; those defaults cost
#: the client process 5.5-6.5 % of a core and each worker process 4.0-4.7 % beside its task,
#: these 1.0-1.1 % and 0.5 % (``benchmarks/bench_sweep.py --monitoring``; docs/sweeps.md).
#: A worker over its memory limit is still stopped, within 0.5 s instead of 0.1 s.
QUIET_MONITORING = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.worker.profile.enabled": False,
}


def worker_env(cores_per_worker: int = 1) -> dict:
    """The worker processes' environment: numba's pool of ``cores_per_worker`` threads, BLAS and OpenMP 1.

    A relax run of N ≥ 4000 grains and an analysis in a worker then use its cores
    (``threads=None`` in relax: up to the pool, one thread while that measures faster).
    """
    return dict(WORKER_ENV, NUMBA_NUM_THREADS=str(int(cores_per_worker)))


def local_workers(config: SweepConfig, workers: int | None = None) -> tuple[int, int]:
    """``(workers, cores_per_worker)`` of a LocalCluster: ``--workers``, else ``[dask] workers``,
    where ``"auto"`` is the cores of this process's affinity divided by ``cores_per_worker``
    (at least 1): workers × cores per worker = the machine."""
    from relax._threads import available_cores

    per = int(config.dask["cores_per_worker"])
    n = workers or config.dask["workers"]
    if n == "auto":
        n = max(1, available_cores() // per)
    return int(n), per


def error_text(future) -> tuple[str, str]:
    exc = future.exception()
    tb = future.traceback()
    text = f"{type(exc).__name__}: {exc}"
    tb_text = "".join(traceback.format_tb(tb)) if tb is not None else ""
    return text, tb_text


@contextlib.contextmanager
def make_client(config: SweepConfig, scheduler: str | None, workers: int | None, quiet: bool = True):
    """The sweep's Dask client: to ``scheduler`` (else ``[dask] scheduler``) if given, else to a
    LocalCluster of :func:`local_workers` worker processes with :func:`worker_env`, one task per
    worker thread at a time, and Dask's monitoring set to :data:`QUIET_MONITORING` (``quiet=False``
    keeps Dask's defaults, for the benchmark that compares them)."""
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

    n_workers, per_worker = local_workers(config, workers)
    env = worker_env(per_worker)
    settings = {
        **(QUIET_MONITORING if quiet else {}),
        "distributed.scheduler.allowed-failures": config.dask["allowed_failures"],
        # one task per worker thread at a time, so that "running" means running
        "distributed.scheduler.worker-saturation": 1.0,
    }
    old_env = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # inherited by the spawned workers as well
    try:
        with dask.config.set(settings):
            cluster = LocalCluster(
                n_workers=n_workers,
                threads_per_worker=config.dask["threads_per_worker"],
                processes=True,
                dashboard_address=":0",
                env=dict(env),
                memory_limit=config.dask["memory_limit"],
                silence_logs=logging.CRITICAL,
            )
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


def drive(config, specs, todo, rows, outdir, client, runner, analyzer, prog, rank=None, hold=False, cost=None) -> None:
    """Submit the runs to Dask and collect them, with progress, until all have ended.

    A run is submitted once the runs it depends on have finished (the client
    keeps the dependency graph: the tasks exchange files, not data, so every
    task is a root task that the scheduler may place on any worker). With ``hold`` a run is
    submitted only when a worker thread is free, so a free thread always takes the ready run of
    highest rank. Without it every ready run is submitted at once, and Dask hands each to some
    worker right away: each run is its own task group, and the scheduler queues only groups of
    more than twice its threads, whatever ``worker-saturation`` says. A run then waits behind
    another on a busy worker while a worker may be idle; but an adaptive cluster sees the whole
    demand and scales to it. Runs start in the
    plan's order (LS packings, then N, seed, line, μ; :func:`compare.sweep.plan.expand_runs`):
    each task's Dask ``priority`` is its rank from the end, because without it the scheduler
    started the *last* submitted runs first (seed 3's μ = ∞ RLP runs, the longest, on the
    paper-n10000 sweep), so that hours passed before a single line had a point. ``rank`` (run id
    -> priority, :func:`compare.sweep.schedule.priorities`) replaces that order, e.g. longest first.
    ``cost`` (run id -> an earlier sweep's wall time, s, or None) is the ETA's prior
    (:func:`compare.sweep.progress.eta`).  Every ``prog.run_interval`` s each running run of a
    runner that checkpoints gets a line saying where it is, from its latest checkpoint's header
    (:func:`compare.sweep.progress.run_line`).
    """
    from distributed import wait

    token = uuid.uuid4().hex[:8]
    topic = f"coordinon-sweep-{token}"
    paths = {x.id: str(run_path(outdir, x)) for x in specs}
    todo_ids = {x.id for x in todo}
    ended: dict[str, str] = {}  # id -> "finished" / "error" / ..., for runs of this invocation
    if rank is None:  # Dask: a higher priority runs first
        rank = priorities(todo, specs)
    # not submitted yet, highest priority first
    waiting = sorted(todo, key=lambda x: -rank[x.id])
    pending: set = set()
    by_key: dict = {}
    failed_ids: set = set()
    n_workers = n_slots = 1
    checkpointed = _accepts_checkpoint(runner)  # a runner without checkpoints has no run lines

    def poll_workers() -> dict | None:
        """The scheduler's workers now (address -> info), or None if it does not answer; keeps
        the last known worker count and task slots (their threads, at least 1)."""
        nonlocal n_workers, n_slots
        try:
            info = client.scheduler_info().get("workers", {})
        except (OSError, TimeoutError):
            return None
        n_workers = len(info) or n_workers
        n_slots = max(1, sum(w.get("nthreads", 1) for w in info.values()))
        return info

    def submit_ready():
        # With hold, only as many runs as there are free task slots, the next free slot taking the
        # ready run of highest priority: the list schedule of compare.sweep.schedule.estimate.
        free = n_slots - len(pending) if hold else len(waiting)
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
            elif free > 0 and all(d in ended for d in deps):
                free -= 1
                # an RCP run reads its LS packing
                spec = s.with_inputs(**({"ls": paths[s.depends[-1]]} if s.depends else {}))
                fut = client.submit(
                    execute_run,
                    spec,
                    runner,
                    analyzer,
                    config.analysis_options,
                    str(outdir),
                    event_topic=topic,
                    key=f"{s.id}-{token}",
                    pure=False,
                    retries=config.dask["retries"],
                    priority=rank[s.id],
                )
                by_key[fut.key] = s
                pending.add(fut)
            else:
                still.append(s)
        waiting[:] = still

    try:
        poll_workers()
        submit_ready()
        while pending or waiting:
            if not pending:  # cannot happen: with no run pending a slot is free and some run is ready
                raise RuntimeError(f"sweep engine: runs {[x.id for x in waiting]} wait for runs never submitted")
            try:
                done, rest = wait(pending, timeout=prog.interval, return_when="FIRST_COMPLETED")
                rest = set(rest)
            except TimeoutError:  # nothing finished within one progress interval
                done, rest = set(), set(pending)
            pending.clear()
            pending.update(rest)
            starts = start_events(client, topic)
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
                    prog.event(
                        f"{row['status']} {s.id} in {row['wall_s'] or 0:.1f} s on {row['worker']}"
                        + (f" (attempt {attempts})" if attempts > 1 else "")
                        + extra
                    )
                else:
                    text, tb = error_text(fut) if fut.status == "error" else (f"task {fut.status}", "")
                    row.update(status="failed", error=text, traceback=tb, attempts=attempts)
                    failed_ids.add(s.id)
                    prog.event(f"FAILED {s.id}: {text}")
            if done:
                del done, fut  # release the results: a worker that dies later takes none with it
                write_index(outdir, [rows[x.id] for x in specs])
            # one question to the scheduler per loop: the slots for submit_ready, the workers for
            # the progress line; a lost connection must not end the loop
            workers_info = poll_workers()
            submit_ready()  # freed slots, and workers that joined since
            running: dict = {}  # run id -> (spec, seconds run: since its latest start, plus its checkpoint's)
            if workers_info is not None:
                threads = sum(w.get("nthreads", 1) for w in workers_info.values())
                now = time.time()
                for f in pending:
                    s = by_key[f.key]
                    if s.id in starts and starts[s.id][-1][0] in workers_info:
                        _, t_start, resumed = starts[s.id][-1]
                        running[s.id] = (s, now - t_start + resumed)
                # a run waiting for its retry still has its last start on a live worker: keep the newest
                if len(running) > threads:
                    running = dict(sorted(running.items(), key=lambda kv: kv[1][1])[:threads])
            n_done = sum(r["status"] in ("done", "unconverged") for r in rows.values())
            reused = sum(1 for r in rows.values() if r["resumed"])
            left = [by_key[f.key] for f in pending if by_key[f.key].id not in running] + list(waiting)
            left.sort(key=lambda x: -rank[x.id])  # the order free workers take them
            prog.status(
                n_done,
                reused,
                len(running),
                len(failed_ids),
                n_workers,
                eta(rows, left, list(running.values()), n_workers, cost),
            )
            if running and checkpointed and prog.runs_due():  # where each running run is, from its checkpoint
                from hardpack.checkpoint import checkpoint_header

                for rid, (s, elapsed) in sorted(running.items()):
                    prog.event(run_line(rid, elapsed, checkpoint_header(checkpoint_path(outdir, s))))
    except BaseException:
        for f in pending:
            f.cancel()
        write_index(outdir, [rows[x.id] for x in specs])
        raise


def start_events(client, topic) -> dict:
    """run id -> list of (worker address, start time, seconds its checkpoint had run), one per
    start of the run, in order."""
    out: dict[str, list] = {}
    try:
        events = client.get_events(topic)
    except Exception:
        return out
    for stamp, msg in events:
        if isinstance(msg, dict) and msg.get("event") == "start":
            start = (msg.get("worker"), float(msg.get("time", stamp)), float(msg.get("resumed_s", 0.0)))
            out.setdefault(msg["id"], []).append(start)
    return out
