"""Sweep engine cost: Dask overhead per run, and the shipped smoke sweep end to end.

What a user compares with: running the same runs one after another in a plain Python loop
(``overhead`` table: the engine's cost per run over a bare ``runner(spec)`` call), and the
<2 minute CI target of ``sweeps/smoke.toml`` (``--smoke``).

    .venv/bin/python benchmarks/bench_sweep.py            # engine overhead only (~1 min)
    .venv/bin/python benchmarks/bench_sweep.py --smoke    # + the real smoke sweep (~30 s)
    .venv/bin/python benchmarks/bench_sweep.py --seeds 4  # + the seeds knob: accuracy vs cost (~2 min)
    .venv/bin/python benchmarks/bench_sweep.py --single 2000   # + single N=2000 runs (~15 min)
    .venv/bin/python benchmarks/bench_sweep.py --order    # + the queue order on 4 and 16 workers (~2 min)
    .venv/bin/python benchmarks/bench_sweep.py --no-overhead --eta   # the ETA replayed over docs/*/index.jsonl (< 1 s)
    .venv/bin/python benchmarks/bench_sweep.py --no-overhead --monitoring   # Dask's monitoring: defaults vs quiet (~3 min)

Prints a table and writes ``benchmarks/results/bench_sweep.json`` with the machine
(``platform``, ``os.cpu_count()``, load average before and after each section); sections not
run this time keep their earlier results in the file.  Numbers were taken on a
shared 2-core machine with other work running: read them with the recorded load.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"


def sleep_runner(spec):
    """A stand-in run: ``options['sleep']`` seconds of waiting, then a random packing of N spheres."""
    import hardpack

    time.sleep(spec.options.get("sleep", 0.0))
    rng = np.random.default_rng([spec.seed, spec.n])
    info = {} if spec.kind == "ls" else {"converged": True}
    return hardpack.Packing(rng.random((spec.n, 3)) * 10.0, 0.2, 10.0, info=info)


SWEEP = """
[sweep]
name = "bench"
n = [50]
seeds = {seeds}
mu = [0, 0.01, 0.1, 1, "inf"]
runner = "compare.sweep.config:mu_label"
[generator]
sleep = {sleep}
[relax.options]
sleep = {sleep}
[analysis]
enabled = false
report = false
[dask]
retries = 0
"""


def overhead(workers: int = 2) -> tuple[float, list[dict]]:
    """(LocalCluster start-up s, one row per stand-in run length)."""
    from compare.sweep import execute_run, expand_runs, parse_sweep, run_sweep
    from compare.sweep.cluster import make_client

    rows = []
    cfg0 = parse_sweep(SWEEP.format(seeds=[1], sleep=0.0))
    t0 = time.perf_counter()
    with make_client(cfg0, None, workers) as client:
        startup = time.perf_counter() - t0
        for sleep in (0.0, 0.5):
            cfg = parse_sweep(SWEEP.format(seeds=list(range(1, 5)), sleep=sleep))
            specs = expand_runs(cfg)
            with tempfile.TemporaryDirectory() as tmp:
                (Path(tmp) / "serial" / "packings").mkdir(parents=True)
                t0 = time.perf_counter()
                for s in specs:  # the plain loop: the same runs, the same file writes, no Dask
                    execute_run(s, sleep_runner, None, {}, str(Path(tmp) / "serial"))
                serial = time.perf_counter() - t0
                t0 = time.perf_counter()
                res = run_sweep(
                    cfg,
                    outdir=Path(tmp) / "dask",
                    runner=sleep_runner,
                    analyzer=None,
                    client=client,
                    stream=io.StringIO(),
                    report=False,
                )
                dask_wall = time.perf_counter() - t0
                assert res.exit_status == 0
            ideal = serial / workers
            rows.append(
                {
                    "runs": len(specs),
                    "sleep_s": sleep,
                    "workers": workers,
                    "serial_loop_s": serial,
                    "dask_sweep_s": dask_wall,
                    "ideal_parallel_s": ideal,
                    "overhead_per_run_s": (dask_wall - ideal) / len(specs),
                }
            )
    return startup, rows


def table_runner(spec):
    """A stand-in run that waits ``options['sleep_table'][id]`` seconds (a JSON file), then returns a
    small random packing: the sweep's schedule without its work."""
    import hardpack

    table = json.loads(Path(spec.options["sleep_table"]).read_text())
    time.sleep(table[spec.id])
    rng = np.random.default_rng([spec.seed, spec.n])
    info = {} if spec.kind == "ls" else {"converged": True}
    return hardpack.Packing(rng.random((50, 3)) * 10.0, 0.2, 10.0, info=info)


def _warm_up():
    import h5py  # noqa: F401

    import compare.sweep.runs  # noqa: F401
    import hardpack  # noqa: F401


def queue_order(workers=(4, 16), scale: float = 1000.0) -> dict:
    """The paper-n10000 sweep's queue on W Dask workers, both orders, with stand-in runs that wait
    1/scale of the committed index's wall times: measured sweep wall time against the replay
    (compare.sweep.schedule.estimate) of the same times, with the engine holding runs back until a
    worker is free (``hold``, its default on its own cluster) and without (every run submitted at
    once, the default for a client of the user's). The waits use no CPU, so W may exceed the cores."""
    import dataclasses

    from compare.sweep import expand_runs, load_sweep, run_sweep
    from compare.sweep.cluster import make_client
    from compare.sweep.schedule import estimate, read_costs, run_costs

    costs_index = ROOT / "docs" / "paper-sweep-n10000" / "index.jsonl"
    base = load_sweep(ROOT / "sweeps" / "paper-n10000.toml")
    cost = run_costs(expand_runs(base), read_costs(costs_index))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        table = Path(tmp) / "sleeps.json"
        table.write_text(json.dumps({k: v / scale for k, v in cost.items()}))
        opts = {"sleep_table": str(table)}
        cfg = dataclasses.replace(base, relax_options=opts, generator=opts, analysis=False, report=False)
        specs = expand_runs(cfg)
        waits = {k: v / scale for k, v in cost.items()}  # run ids do not depend on the options
        for w in workers:
            t0 = time.perf_counter()
            with make_client(cfg, None, w) as client:
                startup = time.perf_counter() - t0
                client.run(_warm_up)  # the first run of each worker would pay its imports
                for order, hold in (("plan", True), ("longest", True), ("plan", False), ("longest", False)):
                    t0 = time.perf_counter()
                    res = run_sweep(
                        cfg,
                        outdir=Path(tmp) / f"w{w}-{order}-{hold}",
                        hold=hold,
                        runner=table_runner,
                        analyzer=None,
                        client=client,
                        stream=io.StringIO(),
                        report=False,
                        order=order,
                        costs=costs_index,
                    )
                    wall = time.perf_counter() - t0
                    assert res.exit_status == 0
                    replay = estimate(specs, waits, w, order)
                    rows.append(
                        {
                            "workers": w,
                            "order": order,
                            "hold": hold,
                            "runs": len(specs),
                            "scale": scale,
                            "cluster_startup_s": startup,
                            "measured_s": wall,
                            "replay_s": replay.wall_s,
                            "lower_bound_s": max(replay.busy_s / w, replay.longest_s),
                            "measured_over_replay": wall / replay.wall_s,
                            "as_paper_n10000_h": wall * scale / 3600,
                        }
                    )
    return {"costs": str(costs_index.relative_to(ROOT)), "sweep": "sweeps/paper-n10000.toml", "rows": rows}


def _kind_mean_eta(rows_by_id, spec) -> float:
    """The ETA's former rule, for comparison: the mean wall time over every finished run of the kind."""
    walls = [r["wall_s"] for r in rows_by_id.values() if r["kind"] == spec.kind]
    walls = walls or [r["wall_s"] for r in rows_by_id.values()]
    return sum(walls) / len(walls)


# the prior a user would give with --costs: the committed sweep nearest to each (another N, or
# the same N without rolling resistance)
ETA_PRIORS = {
    "paper-sweep-n10000": "paper-sweep-n2000",
    "paper-sweep-n2000": "paper-sweep-n10000",
    "paper-sweep": "paper-sweep-n2000",
    "paper-sweep-rolling": "paper-sweep",
}


def eta_replay() -> dict:
    """How far the sweep ETA's estimate of one run is from its outcome, replayed over the committed
    indexes: each finished relaxation estimated (compare.sweep.progress.eta, one worker, nothing
    else waiting) from the runs that had finished before it started, against its own wall time;
    the former rule (the kind's mean over every μ) beside it, and the ETA with ``--costs`` of
    another committed sweep (:data:`ETA_PRIORS`: run_costs scales a run of another N by N) as its
    prior.  Recorded times only: no run is made, and the machine does not enter."""
    import math
    import statistics
    from types import SimpleNamespace

    from compare.sweep.progress import eta
    from compare.sweep.schedule import read_costs, run_costs

    out = []
    for index in sorted((ROOT / "docs").glob("*/index.jsonl")):
        rows = [json.loads(line) for line in index.read_text().splitlines() if line.strip()]
        rows = [
            r
            for r in rows
            if r["status"] in ("done", "unconverged") and r["wall_s"] and r["kind"] != "ls" and r["started"]
        ]
        specs = [SimpleNamespace(id=r["id"], kind=r["kind"], n=r["n"], mu=r["mu"]) for r in rows]
        source = ETA_PRIORS.get(index.parent.name)
        prior = run_costs(specs, read_costs(ROOT / "docs" / source)) if source else None
        logs = {"nearest_mu": [], "kind_mean": [], "with_costs": []}
        for r, spec in zip(rows, specs):
            before = {p["id"]: p for p in rows if p["finished"] <= r["started"]}
            if not before:
                continue
            logs["nearest_mu"].append(abs(math.log(eta(before, [spec], [], 1) / r["wall_s"])))
            logs["kind_mean"].append(abs(math.log(_kind_mean_eta(before, spec) / r["wall_s"])))
            if prior is not None:
                logs["with_costs"].append(abs(math.log(eta(before, [spec], [], 1, prior) / r["wall_s"])))
        if not logs["nearest_mu"]:
            continue
        row = {"index": str(index.relative_to(ROOT)), "runs": len(logs["nearest_mu"]), "costs": source}
        for rule, v in logs.items():
            row[rule] = (
                {
                    "median_factor": math.exp(statistics.median(v)),
                    "mean_abs_ln": statistics.fmean(v),
                    "worst_factor": math.exp(max(v)),
                }
                if v
                else None
            )
        out.append(row)
    return {"rows": out}


# sweeps made in one invocation on one LocalCluster (no run reused, one machine), where each
# moment's remaining wall time is known from the index
ETA_TIMELINES = ("paper-sweep", "paper-sweep-rolling")


def eta_timeline() -> dict:
    """The whole sweep's ETA replayed at each moment a run finished, against the wall time that
    was in fact left: finished runs as the ETA saw them, the running ones with their elapsed
    times, the waiting ones in the order they started.  The ETA (``compare.sweep.progress.eta``:
    greedy list scheduling on the workers) beside the sum of the remainders / workers, its former
    combination; both from the same per-run estimates.  Recorded times only."""
    import datetime as dt
    import math
    import statistics
    from types import SimpleNamespace

    from compare.sweep.progress import eta

    def t_of(x):
        return dt.datetime.fromisoformat(x).timestamp()

    out = []
    for name in ETA_TIMELINES:
        rows = [json.loads(line) for line in (ROOT / "docs" / name / "index.jsonl").read_text().splitlines()]
        rows = [r for r in rows if r["started"] and r["finished"] and not r["resumed"]]
        workers = len({r["worker"] for r in rows})
        end = max(t_of(r["finished"]) for r in rows)
        specs = {r["id"]: SimpleNamespace(id=r["id"], kind=r["kind"], n=r["n"], mu=r["mu"]) for r in rows}
        logs = {"list_scheduling": [], "sum_over_workers": []}
        no_eta = 0
        for t in sorted({t_of(r["finished"]) for r in rows} - {end}):
            done = {r["id"]: r for r in rows if t_of(r["finished"]) <= t}
            running = [
                (specs[r["id"]], t - t_of(r["started"])) for r in rows if t_of(r["started"]) <= t < t_of(r["finished"])
            ]
            waiting = [specs[r["id"]] for r in sorted(rows, key=lambda r: r["started"]) if t_of(r["started"]) > t]

            one = {sp.id: eta(done, [sp], [], 1) for sp in [*waiting, *(sp for sp, _ in running)]}
            summed = (
                sum(one[sp.id] for sp in waiting) + sum(max(one[sp.id] - el, 0.0) for sp, el in running)
            ) / workers
            left = end - t
            now = eta(done, waiting, running, workers)
            if now is None:  # "--": only runs past their estimates are left; the sum / workers said 0
                no_eta += 1
                continue
            logs["list_scheduling"].append(abs(math.log(now / left)))
            logs["sum_over_workers"].append(abs(math.log(max(summed, 1.0) / left)))  # 0 counts as 1 s
        row = {
            "index": f"docs/{name}/index.jsonl",
            "workers": workers,
            "moments": len(logs["sum_over_workers"]),
            "moments_without_eta": no_eta,
        }
        for rule, v in logs.items():
            row[rule] = {"median_factor": math.exp(statistics.median(v)), "worst_factor": math.exp(max(v))}
        out.append(row)
    return {"rows": out}


def _spin(t_from: float, t_to: float) -> int:
    """A worker task standing in for a relax run: a nogil numba loop in chunks of about 1 ms until
    ``t_to`` (epoch s); returns the chunks that ended within [t_from, t_to]."""
    import numba

    @numba.njit(nogil=True, cache=False)
    def chunk(n):
        x = 0.0
        for i in range(n):
            x = x * 0.999999 + 1e-3 * (i & 7)
        return x

    chunk(10)
    count, sink = 0, 0.0
    while (now := time.time()) < t_to:
        sink += chunk(400_000)
        count += now >= t_from
    return count + (sink < 0)  # the sum keeps the loop from being optimised away; it is never < 0


def monitoring_cost(reps: int = 2, seconds: float = 30.0, workers: int = 2) -> dict:
    """What Dask's own monitoring costs beside long tasks: a LocalCluster from
    ``compare.sweep.cluster.make_client`` with Dask's defaults against QUIET_MONITORING, ``workers``
    workers each running one nogil numba task (:func:`_spin`), alternating, ``reps`` times each.
    Over a window of ``seconds``: the CPU of this process (client, scheduler, nannies) and of each
    worker's threads other than the task's, in cores, and the tasks' throughput (chunks/s)."""
    import psutil

    from compare.sweep import load_sweep
    from compare.sweep.cluster import make_client

    cfg = load_sweep(ROOT / "sweeps" / "smoke.toml")
    me = psutil.Process()

    def snap(procs):
        t = me.cpu_times()
        threads = [{th.id: th.user_time + th.system_time for th in p.threads()} for p in procs]
        return time.time(), t.user + t.system, threads

    rows = []
    for rep in range(reps):
        for quiet in (False, True):
            with make_client(cfg, None, workers, quiet=quiet) as client:
                pids = list(client.run(os.getpid).values())
                procs = [psutil.Process(pid) for pid in pids]
                t_from = time.time() + 5.0  # numba compiles the task first
                t_to = t_from + seconds
                futs = [
                    client.submit(_spin, t_from, t_to, pure=False, key=f"spin-{i}-{rep}-{quiet}")
                    for i in range(workers)
                ]

                time.sleep(max(t_from - time.time(), 0.0))
                a = snap(procs)
                time.sleep(max(t_to - time.time(), 0.0))
                b = snap(procs)
                chunks = client.gather(futs)
            dt = b[0] - a[0]
            other, task = [], []
            for x, y in zip(a[2], b[2]):
                d = {k: v - x.get(k, 0.0) for k, v in y.items()}
                top = max(d, key=d.get)
                task.append(d[top] / dt)
                other.append(sum(v for k, v in d.items() if k != top) / dt)
            rows.append(
                {
                    "monitoring": "quiet" if quiet else "dask defaults",
                    "rep": rep,
                    "window_s": dt,
                    "client_process_cores": (b[1] - a[1]) / dt,
                    "worker_other_threads_cores": other,
                    "task_thread_cores": task,
                    "task_chunks_per_s": [c / seconds for c in chunks],
                    "loadavg": os.getloadavg(),
                }
            )
    return {"workers": workers, "seconds": seconds, "settings": "compare.sweep.cluster.QUIET_MONITORING", "rows": rows}


def smoke(workers: int = 2) -> dict:
    from compare.sweep import read_index, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_sweep(
            ROOT / "sweeps" / "smoke.toml", outdir=Path(tmp) / "smoke", workers=workers, stream=io.StringIO()
        )
        wall = time.perf_counter() - t0
        rows = read_index(Path(tmp) / "smoke")
    return {
        "sweep": "sweeps/smoke.toml",
        "workers": workers,
        "wall_s": wall,
        "exit_status": res.exit_status,
        "report": res.report is not None,
        "report_error": res.report_error,
        "runs": [
            {
                "id": r["id"],
                "status": r["status"],
                "wall_s": r["wall_s"],
                "phi": (r["analysis"] or {}).get("phi"),
                "Z": (r["analysis"] or {}).get("Z"),
            }
            for r in rows
        ],
    }


def single_runs(n: int, mus=(0.0, 1.0, 1e6), seed: int = 1) -> list[dict]:
    """One after another, in this process: the LS run and the RCP/RLP runs at each μ, N = n.

    These are the runs of a sweep (``pipeline_runner``), timed one by one: the numbers that
    size a sweep (total ≈ Σ run times / workers) and a cluster job's walltime (the slowest run).
    """
    from compare.sweep import RunSpec, pipeline_runner

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ls_path = Path(tmp) / "ls.h5"
        t0 = time.perf_counter()
        ls = pipeline_runner(
            RunSpec(
                id="ls", kind="ls", n=n, seed=seed, mu=None, mu_value=None, depends=(), scene=None, options={}, key=""
            )
        )
        rows.append(
            {
                "kind": "ls",
                "n": n,
                "mu": None,
                "wall_s": time.perf_counter() - t0,
                "phi": ls.packing_fraction,
                "Z": None,
                "converged": None,
            }
        )
        ls.write(ls_path)
        for proto in ("rcp", "rlp"):
            for mu in mus:
                spec = RunSpec(
                    id=proto,
                    kind=proto,
                    n=n,
                    seed=seed,
                    mu=mu,
                    mu_value=mu,
                    depends=(),
                    scene=str(ROOT / "scenes" / f"{proto}-line.toml"),
                    options={},
                    key="",
                ).with_inputs(ls=ls_path)
                t0 = time.perf_counter()
                p = pipeline_runner(spec)
                rows.append(
                    {
                        "kind": proto,
                        "n": n,
                        "mu": mu,
                        "wall_s": time.perf_counter() - t0,
                        "phi": p.packing_fraction,
                        "Z": p.info.get("Z"),
                        "converged": p.info.get("converged"),
                        "steps": p.info.get("steps"),
                        "loadavg": os.getloadavg()[0],
                    }
                )
                print(
                    f"  {proto} N={n} mu={mu:g}: {rows[-1]['wall_s']:.1f} s, phi={rows[-1]['phi']:.4f} "
                    f"Z={rows[-1]['Z']:.3f}",
                    flush=True,
                )
    return rows


def seeds_accuracy(n: int = 300, n_seeds: int = 4, mus=(0.0, 1.0), workers: int = 2) -> dict:
    """The statistical knob of a sweep: the number of seeds.

    Runs a real sweep (both protocols, μ in ``mus``, seeds 1..n_seeds, N = n, no per-run
    analysis) and tabulates, for the first k seeds, the mean and standard error of φ and of
    the relaxer's mechanical Z per (protocol, μ) against the core-seconds those runs cost.
    """
    import hardpack
    from compare.sweep import parse_sweep, read_index, run_sweep

    mu_list = ", ".join(repr(float(m)) for m in mus)
    text = f"""
[sweep]
name = "seeds"
n = [{n}]
seeds = {list(range(1, n_seeds + 1))}
mu = [{mu_list}]
[relax]
rcp_scene = "{ROOT / "scenes" / "rcp-line.toml"}"
rlp_scene = "{ROOT / "scenes" / "rlp-line.toml"}"
[analysis]
enabled = false
report = false
"""
    cfg = parse_sweep(text, ROOT / "sweeps" / "_bench_seeds.toml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_sweep(cfg, outdir=Path(tmp) / "seeds", workers=workers, stream=io.StringIO())
        wall = time.perf_counter() - t0
        rows = read_index(Path(tmp) / "seeds")
        values = {}
        for r in rows:
            p = hardpack.read(Path(tmp) / "seeds" / r["path"])
            values[r["id"]] = (p.packing_fraction, p.info.get("Z"), r["wall_s"])
    table = []
    for proto in ("rcp", "rlp"):
        for mu in mus:
            for k in range(1, n_seeds + 1):
                ids = [f"{proto}_n{n}_s{s}_mu{format(mu, 'g')}" for s in range(1, k + 1)]
                phi = np.array([values[i][0] for i in ids])
                z = np.array([values[i][1] for i in ids])
                cost = sum(values[i][2] for i in ids)
                if proto == "rcp":
                    cost += sum(values[f"ls_n{n}_s{s}"][2] / len(mus) for s in range(1, k + 1))
                se = lambda a: float(a.std(ddof=1) / np.sqrt(len(a))) if len(a) > 1 else None
                table.append(
                    {
                        "protocol": proto,
                        "mu": mu,
                        "seeds": k,
                        "phi_mean": float(phi.mean()),
                        "phi_stderr": se(phi),
                        "Z_mean": float(z.mean()),
                        "Z_stderr": se(z),
                        "core_s": cost,
                    }
                )
    return {
        "n": n,
        "mus": list(mus),
        "n_seeds": n_seeds,
        "sweep_wall_s": wall,
        "exit_status": res.exit_status,
        "table": table,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="also time the real smoke sweep")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--seeds",
        type=int,
        default=None,
        metavar="K",
        help="also measure the seeds knob: a real sweep N=300, mu = 0 and 1, seeds 1..K",
    )
    ap.add_argument(
        "--single",
        type=int,
        default=None,
        metavar="N",
        help="also time single pipeline runs (LS, RCP and RLP at mu = 0, 1, 1e6) at this N",
    )
    ap.add_argument(
        "--order",
        action="store_true",
        help="also replay the paper-n10000 queue with stand-in runs (1/1000 of its wall times) on 4 and "
        "16 workers, plan order and longest first, against compare.sweep.schedule.estimate (~2 min)",
    )
    ap.add_argument(
        "--eta",
        action="store_true",
        help="also replay the progress line's ETA over the committed indexes (nearest-μ rule against the "
        "former kind mean; recorded wall times only, < 1 s)",
    )
    ap.add_argument(
        "--monitoring",
        action="store_true",
        help="also measure what Dask's monitoring costs beside long tasks: its defaults against "
        "compare.sweep.cluster.QUIET_MONITORING, alternating, twice each (~3 min)",
    )
    ap.add_argument("--no-overhead", action="store_true", help="skip the engine-overhead section")
    args = ap.parse_args(argv)
    from _machine import machine  # benchmarks/_machine.py

    out = {
        "benchmark": "bench_sweep",
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "cpu_count": os.cpu_count(),
        "loadavg_before": os.getloadavg(),
        "machine": machine(),
    }
    t_load = {}  # section -> load average (1, 5, 15 min) at its start and end

    def section(name, fn):
        before = os.getloadavg()
        out[name] = fn()
        t_load[name] = {
            "loadavg_before": before,
            "loadavg_after": os.getloadavg(),
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }

    if not args.no_overhead:
        section("overhead", lambda: overhead(args.workers))
        out["cluster_startup_s"], out["overhead"] = out["overhead"]
        print(f"LocalCluster start-up ({args.workers} worker processes): {out['cluster_startup_s']:.2f} s")
        print(f"{'runs':>5} {'sleep/run':>9} {'serial loop':>11} {'dask sweep':>10} {'ideal':>7} {'overhead/run':>12}")
        for r in out["overhead"]:
            print(
                f"{r['runs']:5d} {r['sleep_s']:8.2f}s {r['serial_loop_s']:10.2f}s {r['dask_sweep_s']:9.2f}s "
                f"{r['ideal_parallel_s']:6.2f}s {r['overhead_per_run_s']:11.3f}s"
            )
    if args.smoke:
        section("smoke", lambda: smoke(args.workers))
        s = out["smoke"]
        print(f"\nsmoke sweep: {s['wall_s']:.1f} s wall with {s['workers']} workers, exit status {s['exit_status']}")
        for r in s["runs"]:
            phi = f"{r['phi']:.4f}" if r["phi"] is not None else "-"
            z = f"{r['Z']:.3f}" if r["Z"] is not None else "-"
            print(f"  {r['id']:22s} {r['status']:11s} {r['wall_s'] or 0:7.1f} s  phi={phi} Z={z}")
    if args.seeds:
        section("seeds", lambda: seeds_accuracy(n_seeds=args.seeds, workers=args.workers))
        acc = out["seeds"]
        print(
            f"\nseeds knob: N={acc['n']}, sweep of {acc['n_seeds']} seeds took {acc['sweep_wall_s']:.1f} s "
            f"(exit status {acc['exit_status']})"
        )
        print(f"{'protocol':>8} {'mu':>4} {'seeds':>5} {'phi':>16} {'Z':>14} {'core-s':>7}")
        for r in acc["table"]:
            pe = f"±{r['phi_stderr']:.4f}" if r["phi_stderr"] is not None else "       "
            ze = f"±{r['Z_stderr']:.3f}" if r["Z_stderr"] is not None else "      "
            print(
                f"{r['protocol']:>8} {r['mu']:4g} {r['seeds']:5d} {r['phi_mean']:8.4f}{pe} "
                f"{r['Z_mean']:7.3f}{ze} {r['core_s']:7.1f}"
            )
    if args.order:
        section("queue_order", queue_order)
        q = out["queue_order"]
        print(f"\nqueue order: {q['sweep']}, stand-in runs waiting 1/1000 of the wall times in {q['costs']}")
        print(
            f"{'workers':>7} {'order':>8} {'hold':>5} {'measured':>9} {'replay':>8} {'bound':>7} {'ratio':>6} "
            f"{'as N=1e4 h':>10}"
        )
        for r in q["rows"]:
            print(
                f"{r['workers']:7d} {r['order']:>8} {str(r['hold']):>5} {r['measured_s']:8.2f}s {r['replay_s']:7.2f}s "
                f"{r['lower_bound_s']:6.2f}s {r['measured_over_replay']:6.3f} {r['as_paper_n10000_h']:10.2f}"
            )
    if args.eta:
        section("eta_replay", eta_replay)
        print("\nETA replay: one relaxation's estimate against its wall time (factor = exp|ln(est/actual)|)")
        print(
            f"{'index':40s} {'runs':>4}  {'nearest-mu median/worst':>23}  {'kind-mean median/worst':>22}  "
            f"{'with --costs median/worst':>25}  costs"
        )
        for r in out["eta_replay"]["rows"]:
            a, b, c = r["nearest_mu"], r["kind_mean"], r["with_costs"]
            with_costs = f"{c['median_factor']:12.2f} / {c['worst_factor']:8.1f}" if c else f"{'--':>23}"
            print(
                f"{r['index']:40s} {r['runs']:4d}  {a['median_factor']:10.2f} / {a['worst_factor']:8.1f}  "
                f"{b['median_factor']:10.2f} / {b['worst_factor']:8.1f}  {with_costs}  {r['costs'] or ''}"
            )
        section("eta_timeline", eta_timeline)
        print("\nETA over a whole sweep's life, at each finished run, against the time in fact left:")
        print(
            f"{'index':40s} {'W':>2} {'moments':>7} {'--':>3}  {'list scheduling median/worst':>28}  "
            f"{'sum/W median/worst':>18}"
        )
        for r in out["eta_timeline"]["rows"]:
            a, b = r["list_scheduling"], r["sum_over_workers"]
            print(
                f"{r['index']:40s} {r['workers']:2d} {r['moments']:7d} {r['moments_without_eta']:3d}  "
                f"{a['median_factor']:15.2f} / {a['worst_factor']:8.1f}  "
                f"{b['median_factor']:8.2f} / {b['worst_factor']:6.1f}"
            )
    if args.monitoring:
        section("monitoring", monitoring_cost)
        print("\nDask's monitoring beside long tasks (cores = CPU s per wall s; one nogil numba task per worker):")
        print(
            f"{'monitoring':>14} {'rep':>3} {'client process':>14} {'worker other threads':>20} {'task threads':>12} {'chunks/s':>15}"
        )
        for r in out["monitoring"]["rows"]:
            w = " ".join(f"{x:.4f}" for x in r["worker_other_threads_cores"])
            t = " ".join(f"{x:.3f}" for x in r["task_thread_cores"])
            c = " ".join(f"{x:.1f}" for x in r["task_chunks_per_s"])
            print(f"{r['monitoring']:>14} {r['rep']:3d} {r['client_process_cores']:14.4f} {w:>20} {t:>12} {c:>15}")
    if args.single:
        print(f"\nsingle runs at N={args.single} (one after another, one process):")
        section("single_runs", lambda: single_runs(args.single))
    out["loadavg_after"] = os.getloadavg()
    print(
        f"\nmachine: {out['platform']}, {out['cpu_count']} cores, load average before "
        f"{out['loadavg_before'][0]:.2f}, after {out['loadavg_after'][0]:.2f}"
    )
    RESULTS.mkdir(exist_ok=True)
    from hardpack.atomic import atomic_path

    # Sections not measured this time keep their earlier numbers (each with its own load and date).
    path = RESULTS / "bench_sweep.json"
    merged = json.loads(path.read_text()) if path.exists() else {}
    merged.update(out)
    merged.setdefault("section_load", {}).update(t_load)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(merged, indent=2) + "\n")
    print(f"wrote {RESULTS / 'bench_sweep.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
