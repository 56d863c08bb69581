"""``coordinon sweep``: run or resume a μ-sweep on Dask (see docs/sweeps.md).

Imports here stay light (this module is loaded by every ``coordinon`` command to register
``sweep``): Dask, numba and the stages load only when the command runs.
"""

from __future__ import annotations

import shlex
import signal
import sys


def _interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _outdir(config, args):
    """The output folder: ``-o``, else the sweep file's ``[sweep] output``."""
    return args.output if args.output is not None else config.output


def _runs_nothing(what: str, args) -> None:
    """Refuse the flags that make runs for a command that makes none (``--status``, ``--estimate``)."""
    clash = [flag for flag, on in (("--only", args.only), ("--resume", args.resume)) if on]
    if clash:
        raise ValueError(f"{what} runs nothing, so it takes no {', '.join(clash)}")


def _cmd_sweep(args) -> int:
    from . import load_sweep, run_sweep  # looked up when the command runs (tests replace run_sweep)

    config = load_sweep(args.sweep_file)
    if args.index_only and not args.merge:
        raise ValueError("--index-only goes with --merge (it says not to copy the merged runs' packing files)")
    if args.merge:
        return _cmd_merge(config, args)
    if args.estimate:
        return _cmd_estimate(config, args)
    if args.status:
        return _cmd_status(config, args)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected an integer >= 1, got {args.workers}")
    # SIGTERM (kill, SLURM at walltime) ends the sweep like Ctrl-C: futures cancelled, index written.
    old = signal.signal(signal.SIGTERM, _interrupt)
    try:
        result = run_sweep(
            config,
            outdir=args.output,
            resume=args.resume,
            scheduler=args.scheduler,
            workers=args.workers,
            report=False if args.no_report else None,
            progress=not args.quiet,
            only=args.only,
            order=args.order,
            costs=args.costs,
        )
    except KeyboardInterrupt:
        outdir = _outdir(config, args)
        again = ["coordinon", "sweep", str(args.sweep_file)] + (["-o", str(args.output)] if args.output else [])
        again += [x for pat in (args.only or []) for x in ("--only", pat)]
        print(
            f"coordinon sweep: interrupted; the runs finished so far are kept in {outdir} and the index is "
            f"written; continue with: {shlex.join(again + ['--resume'])}",
            file=sys.stderr,
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, old)
    unconverged = sum(r["status"] == "unconverged" for r in result.rows)
    print(
        f"sweep {config.name}: {len(result.done)}/{len(result.rows)} runs finished "
        f"({unconverged} unconverged), {len(result.failed)} failed; index {result.index_path}"
        + (f"; report {result.report}" if result.report else "")
    )
    return result.exit_status


def _cmd_status(config, args) -> int:
    from .status import sweep_status

    _runs_nothing("--status", args)
    print("\n".join(sweep_status(config, _outdir(config, args))))
    return 0


def _cmd_estimate(config, args) -> int:
    from pathlib import Path

    from .index import INDEX_NAME, read_index
    from .merge import FINISHED
    from .plan import expand_runs
    from .schedule import estimate_table, format_table, read_costs, run_costs

    _runs_nothing("--estimate", args)
    source = args.costs or config.dask.get("costs") or None
    if source is None:
        raise ValueError(
            "--estimate needs the runs' wall times: give --costs with an earlier sweep's output folder or "
            "index.jsonl (this sweep's, or a similar one's), e.g. --costs docs/paper-sweep-n10000/index.jsonl"
        )
    specs = expand_runs(config)
    rows = read_costs(source)
    cost = run_costs(specs, rows)
    exact = sum(s.id in {r["id"] for r in rows} for s in specs)
    unknown = [s.id for s in specs if cost[s.id] is None]
    workers = [args.workers] if args.workers else [1, 2, 4, 8, 16, 32, 64]
    if any(w < 1 for w in workers):
        raise ValueError(f"--workers: expected an integer >= 1, got {args.workers}")
    print(
        f"sweep {config.name}: {len(specs)} runs; wall times from {source}: {exact} by run id, "
        f"{len(specs) - exact - len(unknown)} from other seeds or N, {len(unknown)} unknown"
        + (" (taken as the longest known)" if unknown else "")
        + "; workers of that machine's speed, one run each"
    )
    print(format_table(estimate_table(specs, cost, workers)))
    # the output folder's finished runs: what is left of the sweep
    index = Path(_outdir(config, args)) / INDEX_NAME
    if index.is_file():
        done = {r["id"] for r in read_index(index.parent) if r.get("status") in FINISHED}
        left = len(specs) - len(done & {s.id for s in specs})
        print(f"\nwhat is left: {left} of {len(specs)} runs ({len(specs) - left} finished in {index.parent})")
        print(format_table(estimate_table(specs, cost, workers, done=done)))
    return 0


def _cmd_merge(config, args) -> int:
    from .merge import merge_sweeps

    clash = [
        flag
        for flag, on in (
            ("--only", args.only),
            ("--resume", args.resume),
            ("--scheduler", args.scheduler),
            ("--workers", args.workers is not None),
            ("--estimate", args.estimate),
            ("--status", args.status),
            ("--order", args.order),
            ("--costs", args.costs),
        )
        if on
    ]
    if clash:
        raise ValueError(f"--merge runs nothing, so it takes no {', '.join(clash)}; merge first, then run")
    outdir = _outdir(config, args)
    result = merge_sweeps(
        config,
        outdir,
        args.merge,
        copy_files=not args.index_only,
        event=None if args.quiet else lambda t: print(t, file=sys.stderr),
    )
    print(
        f"sweep {config.name}: merged {len(result.added)} run(s) ({len(result.copied)} with their files, "
        f"{len(result.already)} already there) into {result.outdir}; {len(result.done)}/{len(result.rows)} "
        f"runs finished, {len(result.pending)} pending; index {result.outdir / 'index.jsonl'}"
    )
    return 0


def register(subparsers) -> None:
    """Add the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep",
        help="run a sweep over N, seeds, protocols and μ on Dask (resumable)",
        description="Generate, relax and analyse every run of a sweep file as Dask tasks, write one packing "
        "file per run and the sweep index, then draw the report. Exit status 1 if any run failed.",
    )
    p.add_argument(
        "sweep_file",
        help="sweep file (TOML) or built-in sweep name, e.g. smoke or sweeps/paper.toml "
        "(`coordinon scenes` lists the built-in ones)",
    )
    p.add_argument(
        "-o", "--output", default=None, help="output folder (default: [sweep] output of the file, else runs/<name>)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="skip finished runs, redo missing or broken ones (needed when the folder holds runs)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="K",
        help="LocalCluster worker processes (default: [dask] workers; auto: the cores of this "
        "process's affinity / [dask] cores_per_worker)",
    )
    p.add_argument(
        "--only",
        action="append",
        default=None,
        metavar="PATTERN",
        help="make only the runs whose ids match this shell pattern, e.g. 'rlp_n10000_s2_*' or '*_mu1' "
        "(repeatable; LS packings that they read come along); the others keep their state",
    )
    p.add_argument(
        "--merge",
        nargs="+",
        default=None,
        metavar="SRC",
        help="run nothing: join the finished runs of these output folders (or index files) of the same "
        "sweep or subsets of it into the output folder, checking every run key against this sweep file",
    )
    p.add_argument(
        "--index-only",
        action="store_true",
        help="with --merge: join the index rows, do not copy packing files (an index kept without its packings)",
    )
    p.add_argument(
        "--order",
        choices=("plan", "longest"),
        default=None,
        help="which ready run a free worker takes first: the plan's order (default: [dask] order, else plan) "
        "or the longest path first, by the wall times of --costs; results do not depend on it",
    )
    p.add_argument(
        "--costs",
        default=None,
        metavar="INDEX",
        help="an earlier sweep's output folder or index.jsonl whose wall times rank the runs for --order longest "
        "and --estimate, and set the progress ETA (default: [dask] costs)",
    )
    p.add_argument(
        "--status",
        action="store_true",
        help="run nothing: print what the output folder holds now (finished, failed and pending runs, "
        "whether a sweep is writing to it, each running run's step, phi and pressure from its checkpoint)",
    )
    p.add_argument(
        "--estimate",
        action="store_true",
        help="run nothing: print how long the sweep takes on 1-64 workers (or --workers K), in the plan's "
        "order and longest first, from the wall times of --costs; and what is left of it, if the output "
        "folder holds finished runs",
    )
    p.add_argument("--no-report", action="store_true", help="do not draw the report at the end")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_sweep)
