"""The sweep engine: :func:`run_sweep` (every run as one Dask task, resumable) and :class:`SweepResult`.

It expands the sweep file into runs (:mod:`~compare.sweep.plan`), takes the finished ones from
the output folder (:mod:`~compare.sweep.index`), has the others made on Dask
(:mod:`~compare.sweep.cluster`, :mod:`~compare.sweep.runs`), writes the index and the summary,
and draws the report from the index (:mod:`~compare.sweep.report`).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
from collections.abc import Callable
from pathlib import Path

from .cluster import drive, make_client
from .config import SweepConfig, load_sweep, resolve_runner
from .index import INDEX_NAME, PACKINGS_DIR, SUMMARY_NAME, output_lock, prepare_rows, write_index, write_json
from .plan import expand_runs, select_runs
from .progress import SweepProgress
from .report import draw_report
from .runs import default_analyzer, runner_name
from .schedule import priorities, read_costs, run_costs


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


def run_sweep(
    config: SweepConfig | str | os.PathLike,
    *,
    outdir=None,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    client=None,
    runner: Callable | None = None,
    analyzer: Callable | None | str = "default",
    report: bool | None = None,
    progress: bool = True,
    stream=None,
    interval: float = 2.0,
    run_interval: float = 60.0,
    only=None,
    order: str | None = None,
    costs=None,
    hold: bool | None = None,
) -> SweepResult:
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
        Draw the report with ``compare.report`` at the end (default ``[analysis] report``),
        from the workers' analysis rows in the index (:mod:`compare.sweep.report`).
    progress : bool
        Progress lines (every ``interval`` s), one line per finished or failed run, and every
        ``run_interval`` s one line per running run with its step, φ and pressure as of its
        latest checkpoint (:func:`~compare.sweep.progress.run_line`; runners that checkpoint).
    stream : file, optional
        Where progress goes (default ``sys.stderr``).
    only : iterable of str, optional
        Make only the runs whose ids match one of these shell-style patterns (and the LS
        packings they read; :func:`~compare.sweep.plan.select_runs`).  The other runs keep their
        files and stay pending in the index if they have none, so a long sweep can be made in
        parts, in one folder or in several that :func:`~compare.sweep.merge.merge_sweeps` joins.
    order : {"plan", "longest"}, optional
        Which ready run a free worker takes first (default ``[dask] order``, else ``"plan"``):
        the plan's order, or the longest path first by the wall times of ``costs``
        (:mod:`compare.sweep.schedule`). It changes when runs start, never what they compute.
    costs : path, optional
        An earlier sweep's output folder or ``index.jsonl`` whose wall times rank the runs for
        ``order = "longest"`` and are the progress ETA's prior (:func:`~compare.sweep.progress.eta`;
        default ``[dask] costs``).
    hold : bool, optional
        Submit a run only when a worker thread is free, so that the next free thread takes the
        ready run of highest priority (:func:`~compare.sweep.cluster.drive`). Default: yes when the
        sweep makes its own client (the LocalCluster or ``scheduler``), no for a ``client`` given
        here, which may be an adaptive cluster that scales with the runs it is handed.

    Returns
    -------
    SweepResult

    Raises
    ------
    FileExistsError
        The output folder holds runs and ``resume`` is False, or another sweep holds its lock.
    ValueError
        A finished file in the output folder was made with other settings, or a pattern of
        ``only`` matches no run.
    """
    if not isinstance(config, SweepConfig):
        config = load_sweep(config)
    if runner is None:
        runner = resolve_runner(config.runner)
    else:
        config = dataclasses.replace(config, runner=runner_name(runner))
    if analyzer == "default":
        analyzer = default_analyzer if config.analysis else None
    specs = expand_runs(config)
    selected = specs if only is None else select_runs(specs, only)
    order = order or config.dask.get("order", "plan")
    costs = costs or config.dask.get("costs") or None
    cost = run_costs(specs, read_costs(costs)) if costs else None
    priorities([], specs, order, cost)  # a bad order, or "longest" without costs, fails before any work
    outdir = Path(outdir if outdir is not None else config.output).resolve()
    (outdir / PACKINGS_DIR).mkdir(parents=True, exist_ok=True)
    prog = SweepProgress(config.name, len(specs), progress, stream, interval, run_interval)

    with output_lock(outdir):
        rows = prepare_rows(outdir, specs, resume, prog.event)
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        summary = {
            "name": config.name,
            "sweep_file": config.path,
            "config": config.to_dict(),
            "started": started,
            "finished": None,
            "runs": len(specs),
        }
        write_json(outdir / SUMMARY_NAME, summary)
        write_index(outdir, [rows[s.id] for s in specs])

        todo = [s for s in selected if rows[s.id]["status"] == "pending"]
        reused = sum(rows[s.id]["status"] != "pending" for s in specs)
        if only is not None:
            # progress counts the selected runs and the finished ones, not the runs left for later
            chosen = {s.id for s in selected}
            prog.total = len(specs) - sum(s.id not in chosen and rows[s.id]["status"] == "pending" for s in specs)
            prog.event(
                f"--only: {len(selected)} of {len(specs)} runs selected, {len(todo)} of them to do; "
                "the others are left as they are"
            )
        elif reused:
            prog.event(f"{reused} of {len(specs)} runs already finished; {len(todo)} to do")
        if todo:
            rank = priorities(todo, specs, order, cost)
            if order != "plan":
                first = max(rank, key=rank.get)
                prog.event(f"order {order}: by the wall times of {costs}; first {first}")
            if client is not None:
                drive(config, specs, todo, rows, outdir, client, runner, analyzer, prog, rank, bool(hold), cost)
            else:
                with make_client(config, scheduler, workers) as own:
                    drive(config, specs, todo, rows, outdir, own, runner, analyzer, prog, rank, hold is not False, cost)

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
            prog.event(
                f"unconverged {r['id']} (relax reported converged = False)"
                + (
                    ""
                    if config.allow_unconverged
                    else "; counts as a failure, set [sweep] allow_unconverged = true to accept it"
                )
            )

        report_dir, report_error = None, None
        if (config.report if report is None else report) and n_done:
            report_dir, report_error = draw_report(outdir, ordered, prog, config.analysis_options)
        status = 0
        if failed or (unconverged and not config.allow_unconverged) or report_error:
            status = 1
        summary.update(
            finished=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            done=n_done,
            failed=len(failed),
            unconverged=len(unconverged),
            reused=reused,
            exit_status=status,
            report=None if report_dir is None else str(report_dir),
            report_error=report_error,
        )
        write_json(outdir / SUMMARY_NAME, summary)
    return SweepResult(outdir=outdir, rows=ordered, exit_status=status, report=report_dir, report_error=report_error)
