"""The sweep engine on a real Dask LocalCluster (2 worker processes), with cheap runners.

The runners below stand in for the pipeline: they are module-level functions
so that the spawned worker processes can import them (this folder is on the
workers' sys.path, which multiprocessing's spawn start copies from pytest).
"""

import io
import json
import logging
import os
import re
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hardpack
from compare.sweep import (
    INDEX_COLUMNS,
    execute_run,
    expand_runs,
    inspect_run,
    parse_sweep,
    read_index,
    run_path,
    run_sweep,
)
from compare.sweep.cluster import QUIET_MONITORING

BOX = 10.0


def cheap_runner(spec):
    """LS: a seeded random packing.  RCP: its LS packing nudged by 1e-3.  RLP: a fresh random one.

    Options (from [relax.options] / [generator]): ``sleep`` seconds, ``fail_mu`` (raise at that μ),
    ``fail_ls`` (raise in every LS run), ``marker_dir`` (write ``<id>@<pid>@<ns>`` on start),
    ``slow_id``/``slow_sleep`` (sleep longer in one run), ``unconverged_mu`` (report
    ``converged = False`` at that finite μ value).
    """
    o = spec.options
    if o.get("marker_dir"):
        Path(o["marker_dir"], f"{spec.id}@{os.getpid()}@{time.time_ns()}").write_text("started\n")
    time.sleep(o.get("slow_sleep", 0.0) if spec.id == o.get("slow_id") else o.get("sleep", 0.0))
    if spec.kind == "ls" and o.get("fail_ls"):
        raise RuntimeError(f"LS generation refused for N={spec.n}")
    if spec.mu is not None and o.get("fail_mu") is not None and spec.mu == o["fail_mu"]:
        raise RuntimeError(f"cheap runner refuses mu={spec.mu}")
    rng = np.random.default_rng([spec.seed, spec.n, 0 if spec.kind == "ls" else 1])
    if spec.kind == "rcp":
        ls = hardpack.read(spec.input("ls"))
        pos = ls.positions + 1e-3 * rng.standard_normal(ls.positions.shape)
    else:
        pos = rng.random((spec.n, 3)) * BOX
    info = {"runner_pid": os.getpid()}
    if spec.kind != "ls":
        info.update(mu=spec.mu_value, converged=spec.mu_value != o.get("unconverged_mu"))
    return hardpack.Packing(pos, 0.2, BOX, info=info)


def checkpointed_runner(spec, checkpoint=None):
    """cheap_runner for a runner that resumes: takes (and ignores) its checkpoint path."""
    return cheap_runner(spec)


def checkpoint_writing_runner(spec, checkpoint=None):
    """cheap_runner whose relaxations first write a relax checkpoint saying where they are."""
    from hardpack.checkpoint import write_checkpoint

    if checkpoint is not None and spec.kind != "ls":
        os.makedirs(os.path.dirname(checkpoint), exist_ok=True)
        head = {"steps": 4200, "phi": 0.5, "pressure_pa": 12.5, "compression": {"stage": "servo"}, "wall_time_s": 0.25}
        write_checkpoint(checkpoint, "relax", {"x": np.zeros(1)}, head)
    return cheap_runner(spec)


def cheap_analyzer(packing, **options):
    return {
        "N": packing.n,
        "phi": packing.packing_fraction,
        "scale": options.get("scale", 1.0),
        "curve": np.arange(3.0),
    }  # arrays are dropped from the index


def never_runner(spec):
    raise AssertionError(f"run {spec.id} should not have been started")


def wrong_type_runner(spec):
    return {"positions": []}


SWEEP = """
[sweep]
name = "test"
n = [20]
seeds = [1, 2]
mu = [0, 0.1, "inf"]
runner = "test_sweep:cheap_runner"
[relax.options]
{relax}
[generator]
{generator}
[analysis]
report = false
[dask]
retries = {retries}
"""


def config(relax="", generator="", retries=0, sweep=""):
    text = SWEEP.format(relax=relax, generator=generator, retries=retries)
    return parse_sweep(text.replace("[sweep]", "[sweep]\n" + sweep, 1))


@pytest.fixture(scope="module")
def client():
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 3, "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        )
        c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def sweep(cfg, outdir, client, **kw):
    kw.setdefault("analyzer", cheap_analyzer)
    kw.setdefault("stream", io.StringIO())
    return run_sweep(cfg, outdir=outdir, client=client, **kw)


def test_execute_run_in_process(tmp_path):
    """The task function itself: writes a complete, marked file; a second call reuses it."""
    (tmp_path / "packings").mkdir()
    cfg = config()
    spec = next(s for s in expand_runs(cfg) if s.id == "rlp_n20_s1_mu0.1")
    row = execute_run(spec, cheap_runner, cheap_analyzer, {"scale": 2.0}, str(tmp_path))
    assert row["status"] == "done" and row["id"] == spec.id and not row["resumed"]
    assert row["analysis"] == {"N": 20, "phi": pytest.approx(20 * 4 / 3 * np.pi * 0.2**3 / 1000), "scale": 2.0}
    p = hardpack.read(run_path(tmp_path, spec))
    assert p.info["sweep_status"] == "done" and p.info["sweep_key"] == spec.key and p.info["sweep_mu"] == 0.1
    assert inspect_run(run_path(tmp_path, spec), spec)[0] == "done"
    again = execute_run(spec, never_runner, cheap_analyzer, {}, str(tmp_path))
    assert again["resumed"] and again["status"] == "done"
    other = next(s for s in expand_runs(cfg) if s.id == "rlp_n20_s2_mu0.1")
    with pytest.raises(TypeError, match=r"returned dict for run rlp_n20_s2_mu0.1; it must return a hardpack.Packing"):
        execute_run(other, wrong_type_runner, None, {}, str(tmp_path))
    assert not run_path(tmp_path, other).exists()


def test_wall_time_of_a_resumed_run_counts_its_checkpoint(tmp_path):
    """A run resumed from its checkpoint: the index's wall time is the whole run's, every
    invocation together (the runner's total ``wall_time_s``, which LS and relax carry across a
    resume, beyond this invocation's share); a fresh run's is this invocation's; a file of the
    older format (only the last invocation in ``sweep_wall_s``) reads back with the runner's total."""
    from compare.sweep.index import row_from_info, run_wall_s

    (tmp_path / "packings").mkdir()
    specs = {s.id: s for s in expand_runs(config())}
    earlier = 5000.0  # seconds its checkpoint had run before this invocation

    def resumed_runner(spec, checkpoint=None):
        t0 = time.perf_counter()
        p = cheap_runner(spec)
        p.info["wall_time_s"] = earlier + (time.perf_counter() - t0)  # the runner's own total
        return p

    spec = specs["rlp_n20_s1_mu0.1"]
    row = execute_run(spec, resumed_runner, None, {}, str(tmp_path))
    info = hardpack.read(run_path(tmp_path, spec)).info
    this_call = info["sweep_wall_s"] - info["sweep_resumed_wall_s"]
    assert 0.0 < this_call < 60.0
    # the checkpoint's share: the runner's total less this call's runner time (≥ its own share)
    assert earlier - this_call < info["sweep_resumed_wall_s"] <= earlier
    assert row["wall_s"] == info["sweep_wall_s"] > earlier
    fresh = execute_run(specs["rlp_n20_s2_mu0.1"], cheap_runner, None, {}, str(tmp_path))
    assert 0.0 < fresh["wall_s"] < 60.0
    assert hardpack.read(run_path(tmp_path, specs["rlp_n20_s2_mu0.1"])).info["sweep_resumed_wall_s"] == 0.0
    # an index of the older version, with only the last invocation: a merge reads the file's time
    from compare.sweep.index import write_index
    from compare.sweep.merge import merge_sweeps

    stale = dict(row, wall_s=1.0)
    write_index(tmp_path, [stale, fresh])
    merged = {r["id"]: r for r in merge_sweeps(config(), tmp_path / "dest", [tmp_path], copy_files=False).rows}
    assert merged[spec.id]["wall_s"] == info["sweep_wall_s"]
    old = {"sweep_wall_s": 983.4, "wall_time_s": 9064.0}  # rlp_n10000_s3_mu0 as first merged
    assert run_wall_s(old) == 9064.0 and row_from_info(spec, old, tmp_path)["wall_s"] == 9064.0
    assert run_wall_s({"sweep_wall_s": 2.0, "wall_time_s": 1.5}) == 2.0  # fresh: making plus analysis
    copied = {"sweep_wall_s": 0.1, "wall_time_s": 300.0, "sweep_copied_from": "/x.h5"}
    assert run_wall_s(copied) == 0.1  # the copied file's time is that of the code that made it


def test_sweep_writes_every_run_and_the_index(tmp_path, client):
    cfg = config(relax="sleep = 0.05")  # long enough that both workers get runs
    res = sweep(cfg, tmp_path, client)
    specs = expand_runs(cfg)
    assert res.exit_status == 0 and len(res.rows) == len(specs) == 2 + 12
    rows = read_index(tmp_path)
    assert [r["id"] for r in rows] == [s.id for s in specs]
    assert all(set(r) == set(INDEX_COLUMNS) for r in rows)
    for s, r in zip(specs, rows):
        assert r["status"] == "done" and r["attempts"] == 1 and r["error"] is None
        p = hardpack.read(tmp_path / r["path"])
        assert p.info["sweep_id"] == s.id and p.info["sweep_key"] == s.key
        assert r["analysis"]["N"] == 20 and "curve" not in r["analysis"]
    byid = {r["id"]: r for r in rows}
    assert byid["rcp_n20_s1_muinf"]["mu"] == "inf" and byid["rcp_n20_s1_muinf"]["mu_value"] == 1e6
    assert byid["rcp_n20_s2_mu0"]["depends_on"] == ["ls_n20_s2"]
    # the RCP run really read its LS packing (the dependency ran first)
    ls = hardpack.read(tmp_path / byid["ls_n20_s2"]["path"])
    rcp = hardpack.read(tmp_path / byid["rcp_n20_s2_mu0.1"]["path"])
    d = rcp.positions - ls.positions
    d -= BOX * np.round(d / BOX)
    assert_allclose(d, 0.0, atol=1e-2)
    summary = json.loads((tmp_path / "sweep.json").read_text())
    assert summary["exit_status"] == 0 and summary["done"] == 14 and summary["failed"] == 0
    # both worker processes took part
    assert len({r["worker"] for r in rows}) == 2


def test_second_run_does_nothing_and_broken_files_are_redone(tmp_path, client):
    markers = tmp_path / "markers"
    markers.mkdir()
    cfg = config(relax=f"marker_dir = '{markers}'", generator=f"marker_dir = '{markers}'")
    sweep(cfg, tmp_path, client)
    assert len(list(markers.iterdir())) == 14
    paths = sorted((tmp_path / "packings").glob("*.h5"))
    mtimes = {p: p.stat().st_mtime_ns for p in paths}
    with pytest.raises(FileExistsError, match="--resume"):
        sweep(cfg, tmp_path, client)
    res = sweep(cfg, tmp_path, client, resume=True)
    assert res.exit_status == 0 and all(r["resumed"] for r in res.rows)
    assert len(list(markers.iterdir())) == 14  # no run was started
    assert {p: p.stat().st_mtime_ns for p in paths} == mtimes

    pk = tmp_path / "packings"
    truncated, garbage, unmarked, missing = (
        pk / "rcp_n20_s1_mu0.1.h5",
        pk / "rlp_n20_s2_muinf.h5",
        pk / "rlp_n20_s1_mu0.h5",
        pk / "ls_n20_s1.h5",
    )
    data = truncated.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    garbage.write_bytes(b"not a packing at all")
    hardpack.Packing(np.zeros((1, 3)), 0.1, 1.0).write(unmarked)  # complete, but not the sweep's
    missing.unlink()
    (pk / ".rcp_n20_s1_mu0.h5.abc.h5.part").write_bytes(b"half")  # a worker killed mid-write
    specs = {s.id: s for s in expand_runs(cfg)}
    assert inspect_run(truncated, specs["rcp_n20_s1_mu0.1"])[0] == "broken"
    assert inspect_run(unmarked, specs["rlp_n20_s1_mu0"])[0] == "broken"
    stream = io.StringIO()
    res = sweep(cfg, tmp_path, client, resume=True, stream=stream)
    redone = {r["id"] for r in res.rows if not r["resumed"]}
    assert redone == {"rcp_n20_s1_mu0.1", "rlp_n20_s2_muinf", "rlp_n20_s1_mu0", "ls_n20_s1"}
    assert res.exit_status == 0
    assert len(list(markers.iterdir())) == 14 + 4
    for p in (truncated, garbage, unmarked, missing):
        assert hardpack.read(p).info["sweep_status"] == "done"
    assert not list(pk.glob(".*.part"))
    assert "redoing rcp_n20_s1_mu0.1: its file is broken" in stream.getvalue()
    # untouched files kept their bytes
    kept = [p for p in paths if p not in (truncated, garbage, unmarked, missing)]
    assert all(p.stat().st_mtime_ns == mtimes[p] for p in kept)


def test_other_settings_are_refused_on_resume(tmp_path, client):
    sweep(config(), tmp_path, client)
    with pytest.raises(ValueError, match="made with other settings.*-o"):
        sweep(config(relax="sleep = 0.0"), tmp_path, client, resume=True)


def test_failures_are_collected_with_their_message(tmp_path, client):
    stream = io.StringIO()
    res = sweep(config(relax="fail_mu = 0.1", retries=1), tmp_path, client, stream=stream)
    failed = {r["id"]: r for r in res.failed}
    assert set(failed) == {f"{p}_n20_s{s}_mu0.1" for p in ("rcp", "rlp") for s in (1, 2)}
    assert res.exit_status == 1
    for r in failed.values():
        assert r["error"] == "RuntimeError: cheap runner refuses mu=0.1"
        assert "cheap_runner" in r["traceback"]
        assert r["attempts"] == 2  # retries = 1
        assert not (tmp_path / r["path"]).exists()
    assert len(res.done) == 14 - 4
    idx = {r["id"]: r for r in read_index(tmp_path)}
    assert idx["rlp_n20_s2_mu0.1"]["status"] == "failed" and "refuses" in idx["rlp_n20_s2_mu0.1"]["error"]
    text = stream.getvalue()
    assert "4 run(s) failed:" in text and "FAILED rcp_n20_s1_mu0.1: RuntimeError: cheap runner refuses" in text
    # resuming retries only the failed ones (here they fail again)
    res2 = sweep(config(relax="fail_mu = 0.1", retries=1), tmp_path, client, resume=True)
    assert {r["id"] for r in res2.rows if not r["resumed"]} == set(failed) and res2.exit_status == 1


def test_unconverged_runs_are_kept_and_flagged(tmp_path, client):
    relax = "unconverged_mu = 1e6"
    stream = io.StringIO()
    res = sweep(config(relax=relax), tmp_path, client, stream=stream)
    flagged = {r["id"] for r in res.rows if r["status"] == "unconverged"}
    assert flagged == {f"{p}_n20_s{s}_muinf" for p in ("rcp", "rlp") for s in (1, 2)}
    assert all(r["converged"] is False for r in res.rows if r["id"] in flagged)
    assert res.exit_status == 1 and "unconverged rcp_n20_s1_muinf" in stream.getvalue()
    # kept: a resume does not redo them; allowed, the same sweep exits 0
    res2 = sweep(config(relax=relax, sweep="allow_unconverged = true"), tmp_path / "b", client)
    assert res2.exit_status == 0 and len([r for r in res2.rows if r["status"] == "unconverged"]) == 4
    res3 = sweep(config(relax=relax), tmp_path, client, resume=True)
    assert all(r["resumed"] for r in res3.rows) and res3.exit_status == 1


def test_failed_dependency_fails_its_dependents(tmp_path, client):
    res = sweep(config(generator="fail_ls = true"), tmp_path, client)
    byid = {r["id"]: r for r in res.rows}
    assert byid["ls_n20_s1"]["error"] == "RuntimeError: LS generation refused for N=20"
    for mu in ("0", "0.1", "inf"):
        assert byid[f"rcp_n20_s1_mu{mu}"]["status"] == "failed"
        assert byid[f"rcp_n20_s1_mu{mu}"]["error"].startswith("dependency ls_n20_s")
        assert byid[f"rlp_n20_s1_mu{mu}"]["status"] == "done"  # RLP does not need the LS packing
    assert res.exit_status == 1


def test_progress_lines(tmp_path, client):
    stream = io.StringIO()
    res = sweep(config(relax="sleep = 0.4"), tmp_path, client, stream=stream, interval=0.3)
    assert res.exit_status == 0
    lines = [ln for ln in stream.getvalue().splitlines() if "waiting" in ln]
    pat = re.compile(
        r"^sweep test: (\d+)/14 done \(\d+ reused\), (\d+) running, (\d+) failed, (\d+) waiting"
        r"(, \d+ workers)?; elapsed \d+:\d\d, ETA (--|\d+:\d\d)$"
    )
    assert len(lines) >= 3, stream.getvalue()
    parsed = [pat.match(ln) for ln in lines]
    assert all(parsed), lines
    done = [int(m.group(1)) for m in parsed]
    assert done == sorted(done) and done[-1] == 14
    assert max(int(m.group(2)) for m in parsed) <= 2  # never more running than worker threads
    assert any(m.group(6) != "--" for m in parsed[:-1])  # an ETA once runs have finished
    assert "done rcp_n20_s1_mu0.1 in 0.4 s" in stream.getvalue()
    quiet = io.StringIO()
    sweep(config(), tmp_path / "q", client, stream=quiet, progress=False)
    assert quiet.getvalue() == ""


def test_killed_worker_loses_only_its_run(tmp_path, client):
    """SIGKILL the worker process that runs one slow run: it is redone elsewhere, all others finish."""
    markers = tmp_path / "markers"
    markers.mkdir()
    target = "rlp_n20_s1_mu0.1"
    cfg = config(
        relax=f"sleep = 0.2\nmarker_dir = '{markers}'\nslow_id = '{target}'\nslow_sleep = 3.0",
        generator=f"marker_dir = '{markers}'",
    )
    out = tmp_path / "out"
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault("res", sweep(cfg, out, client)))
    thread.start()
    deadline = time.time() + 60
    while time.time() < deadline and not list(markers.glob(f"{target}@*")):
        time.sleep(0.05)
    started = list(markers.glob(f"{target}@*"))
    assert started, "the slow run never started"
    killed_pid = int(started[0].name.split("@")[1])
    time.sleep(0.3)  # well inside its 3 s sleep
    os.kill(killed_pid, signal.SIGKILL)
    thread.join(timeout=120)
    assert not thread.is_alive()
    res = result["res"]
    assert res.exit_status == 0 and not res.failed
    byid = {r["id"]: r for r in res.rows}
    assert byid[target]["attempts"] == 2
    assert len(list(markers.glob(f"{target}@*"))) == 2
    p = hardpack.read(out / byid[target]["path"])
    assert p.info["sweep_status"] == "done" and p.info["runner_pid"] != killed_pid
    # every other run started exactly once: only the killed run was redone
    for s in expand_runs(cfg):
        assert hardpack.read(run_path(out, s)).info["sweep_status"] == "done"
        if s.id != target:
            assert len(list(markers.glob(f"{s.id}@*"))) == 1, s.id
    assert not list((out / "packings").glob(".*.part"))


def test_cli_with_its_own_local_cluster(tmp_path, capsys):
    """`coordinon sweep` end to end: LocalCluster, exit status 1 on a failed run, 2 on a refused folder."""
    from hardpack.cli import main

    path = tmp_path / "s.toml"
    path.write_text(
        SWEEP.format(relax="fail_mu = 0.1", generator="", retries=0)
        .replace("seeds = [1, 2]", "seeds = [1]")
        .replace("report = false", "report = false\nenabled = false")
    )
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "FAILED rcp_n20_s1_mu0.1: RuntimeError: cheap runner refuses mu=0.1" in err
    assert len(read_index(out)) == 7
    assert main(["sweep", str(path), "-o", str(out), "-q"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_status_says_what_a_folder_holds_without_running_anything(tmp_path, client, capsys):
    """--status: finished, failed and pending runs, the lock's holder, and a pending run's latest
    checkpoint (step, φ, pressure, its age); no index: an error that names the folder."""
    import socket

    from compare.sweep.index import output_lock
    from compare.sweep.runs import checkpoint_path
    from compare.sweep.status import sweep_status
    from hardpack.checkpoint import write_checkpoint
    from hardpack.cli import main

    path = tmp_path / "s.toml"
    path.write_text(SWEEP.format(relax="fail_mu = 0.1", generator="", retries=0))
    cfg = parse_sweep(path.read_text())
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--status"]) == 2
    assert f"{out}: no index.jsonl, so no sweep has written there" in capsys.readouterr().err
    sweep(cfg, out, client, only=["*_s1_*"])  # seed 1: 6 done (and its LS), the two at mu = 0.1 fail
    running = next(s for s in expand_runs(cfg) if s.id == "rlp_n20_s2_muinf")
    head = {"steps": 4200, "phi": 0.5, "pressure_pa": 12.5, "compression": {"stage": "servo"}, "wall_time_s": 75.0}
    (out / "checkpoints").mkdir(exist_ok=True)
    write_checkpoint(checkpoint_path(out, running), "relax", {"x": np.zeros(1)}, head)
    t_ck = os.path.getmtime(checkpoint_path(out, running))
    lines = sweep_status(cfg, out, now=t_ck + 7.0)
    assert lines[0] == (
        f"sweep test: {out}: 5/14 runs finished (0 unconverged), 2 failed, 7 pending; no sweep is writing to it now"
    )
    assert "  rcp_n20_s1_mu0.1: failed: RuntimeError: cheap runner refuses mu=0.1" in lines
    assert (
        "  rlp_n20_s2_muinf: step 4 200, phi 0.50000, P 12.5 Pa, servo, as of 1:15 into the run; "
        "checkpoint written 0:07 ago"
    ) in lines
    assert lines[-1] == "  6 pending run(s) without a checkpoint (not started, or too short to write one)"
    with output_lock(out):  # as while a sweep writes there
        assert sweep_status(cfg, out)[0].endswith(
            f"a sweep is writing to it now ({socket.gethostname()}:{os.getpid()})"
        )
    assert main(["sweep", str(path), "-o", str(out), "--status"]) == 0
    assert capsys.readouterr().out.splitlines()[0].endswith("no sweep is writing to it now")
    assert main(["sweep", str(path), "-o", str(out), "--status", "--resume"]) == 2
    assert "--status runs nothing, so it takes no --resume" in capsys.readouterr().err


def _worker_pool():
    import dask
    import numba

    return (
        os.environ["NUMBA_NUM_THREADS"],
        int(numba.config.NUMBA_NUM_THREADS),
        os.environ["OMP_NUM_THREADS"],
        {k: dask.config.get(k) for k in QUIET_MONITORING},
    )


def test_local_cluster_workers_get_cores_per_worker():
    """[dask] cores_per_worker reaches the worker processes as numba's pool (workers x cores = the machine),
    and so does the quieter monitoring of Dask (config set in this process, passed on by the nannies)."""
    from compare.sweep.cluster import make_client

    cfg = parse_sweep(SWEEP.format(relax="", generator="", retries=0) + "cores_per_worker = 2\nworkers = 1\n")
    before = os.environ.get("NUMBA_NUM_THREADS")
    with make_client(cfg, None, None) as client:
        pools = list(client.run(_worker_pool).values())
    assert pools == [("2", 2, "1", QUIET_MONITORING)]
    assert os.environ.get("NUMBA_NUM_THREADS") == before  # this process's environment is restored


def packing_config(path, packing):
    """One N = 20, one seed: the LS run copies ``packing`` (``[generator] packing``)."""
    path.write_text(
        SWEEP.format(relax="", generator=f"packing = '{packing}'", retries=0).replace("seeds = [1, 2]", "seeds = [1]")
    )
    from compare.sweep import load_sweep

    return load_sweep(path)


def test_generator_packing_is_copied_as_the_ls_run(tmp_path, client):
    """The LS run's file is the shipped packing with sweep provenance; the RCP runs read it; a changed
    file is refused on --resume."""
    shipped = tmp_path / "ls.h5"
    rng = np.random.default_rng(5)
    hardpack.Packing(rng.random((20, 3)) * BOX, 0.2, BOX, info={"made_by": "test"}).write(shipped)
    cfg = packing_config(tmp_path / "s.toml", shipped)
    out = tmp_path / "out"
    res = sweep(cfg, out, client, runner=cheap_runner)
    assert res.exit_status == 0 and len(res.rows) == 1 + 6
    byid = {r["id"]: r for r in res.rows}
    assert byid["ls_n20_s1"]["kind"] == "ls" and byid["rcp_n20_s1_mu0"]["depends_on"] == ["ls_n20_s1"]
    ls = hardpack.read(out / byid["ls_n20_s1"]["path"])
    src = hardpack.read(shipped)
    assert_allclose(ls.positions, src.positions, rtol=0, atol=0)
    assert ls.info["made_by"] == "test" and "runner_pid" not in ls.info  # copied, the runner was not called
    assert ls.info["sweep_copied_from"] == str(shipped.resolve()) and ls.info["sweep_status"] == "done"
    rcp = hardpack.read(out / byid["rcp_n20_s1_mu0.1"]["path"])
    d = rcp.positions - src.positions
    d -= BOX * np.round(d / BOX)
    assert_allclose(d, 0.0, atol=1e-2)
    assert all(r["resumed"] for r in sweep(cfg, out, client, resume=True).rows)
    # a changed file changes the key of the LS run and of the RCP runs on it
    hardpack.Packing(rng.random((20, 3)) * BOX, 0.2, BOX).write(shipped)
    with pytest.raises(ValueError, match="made with other settings.*packing file"):
        sweep(packing_config(tmp_path / "s.toml", shipped), out, client, resume=True)


def test_generator_packing_of_another_n_is_refused_before_any_run(tmp_path):
    """A [generator] packing of the wrong N stops the sweep when the file is loaded (it used to fail the
    LS run and its RCP runs after the other runs had been computed)."""
    from compare.sweep import SweepFileError

    shipped = tmp_path / "ls_n5.h5"
    hardpack.Packing(np.random.default_rng(1).random((5, 3)) * BOX, 0.2, BOX).write(shipped)
    with pytest.raises(
        SweepFileError,
        match=r"\[generator\] packing: .*ls_n5\.h5' holds N = 5 spheres but the "
        r"sweep has n = 20",
    ):
        packing_config(tmp_path / "s.toml", shipped)


def test_smoke_sweep_real_pipeline(tmp_path):
    """sweeps/smoke.toml end to end (shipped LS packing → relax on both lines → compare.analyze → report).

    This is the README's main job, so it runs in the default suite (43 s on the 2-core machine).

    Physical facts the sweep must reproduce even at N = 300: friction lowers the mechanical
    coordination on both lines (Z(0) ≈ 6 isostatic, Z(∞) → 4), the RCP line keeps φ near the LS
    packing's, and the RLP line loses density with friction.
    """
    root = Path(__file__).resolve().parents[2]
    res = run_sweep(root / "sweeps" / "smoke.toml", outdir=tmp_path, stream=io.StringIO())
    assert res.exit_status == 0, [(r["id"], r["error"]) for r in res.failed]
    # the LS run is the shipped packing data_small/ls_n300_s1.h5, copied
    shipped = hardpack.read(root / "data_small" / "ls_n300_s1.h5")
    ls = hardpack.read(tmp_path / "packings" / "ls_n300_s1.h5")
    assert_allclose(ls.positions, shipped.positions, rtol=0, atol=0)
    assert ls.info["sweep_copied_from"] == str(root / "data_small" / "ls_n300_s1.h5")
    rows = {(r["protocol"], r["mu"]): r for r in read_index(tmp_path) if r["kind"] != "ls"}
    for r in rows.values():
        p = hardpack.read(tmp_path / r["path"])
        assert p.contacts is not None and p.info["converged"]
        assert p.info["mu"] == pytest.approx(r["mu_value"])
        assert r["analysis"]["N"] == 300
    for proto in ("rcp", "rlp"):
        z0, zinf = rows[(proto, 0.0)]["analysis"]["Z"], rows[(proto, "inf")]["analysis"]["Z"]
        assert 5.7 < z0 < 6.3 and zinf < 4.8 and zinf < z0
    phi_rcp = [rows[("rcp", mu)]["analysis"]["phi"] for mu in (0.0, 0.1, 1.0, "inf")]
    assert max(phi_rcp) - min(phi_rcp) < 0.02
    assert rows[("rlp", "inf")]["analysis"]["phi"] < rows[("rlp", 0.0)]["analysis"]["phi"] - 0.02
    assert (tmp_path / "report" / "index.html").is_file()
    # the report's table is the workers' analysis from the index, not a second analysis
    table = json.loads((tmp_path / "report" / "table.json").read_text())
    assert [{k: v for k, v in t.items() if k != "file"} for t in table] == [
        {k: v for k, v in r["analysis"].items() if k != "file"} for r in read_index(tmp_path) if r["kind"] != "ls"
    ]


def test_existing_scheduler_by_address(tmp_path, client):
    """`--scheduler tcp://...`: the sweep connects its own client to a running scheduler."""
    address = client.scheduler.address
    assert address.startswith("tcp://")
    res = run_sweep(config(), outdir=tmp_path, scheduler=address, analyzer=None, stream=io.StringIO())
    assert res.exit_status == 0 and len(res.done) == 14
    pids = set(client.run(os.getpid).values())
    assert {int(r["worker"].rsplit(":", 1)[1]) for r in res.rows} <= pids  # ran on that cluster's workers


def test_interrupted_sweep_says_how_to_continue(tmp_path, capsys, monkeypatch):
    """Ctrl-C or SIGTERM during a sweep: exit 130 and the exact command that resumes it."""
    import compare.sweep
    from hardpack.cli import main

    def interrupted(*a, **k):
        raise KeyboardInterrupt("signal 15")

    monkeypatch.setattr(compare.sweep, "run_sweep", interrupted)
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.format(relax="", generator="", retries=0))
    out = tmp_path / "out dir"
    assert main(["sweep", str(path), "-o", str(out), "-q"]) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and str(out) in err
    assert f"continue with: coordinon sweep {path} -o '{out}' --resume" in err


def test_pipeline_run_continues_from_its_checkpoint_bit_for_bit(tmp_path):
    """A relaxation cut off (here by max_steps, as a sweep stopped mid-run would be) continues
    from the run's checkpoint to the same bits as the uninterrupted run; a checkpoint that
    cannot be read is set aside and the run starts afresh, to the same bits."""
    import dataclasses

    from compare.sweep import load_sweep
    from compare.sweep.runs import _run_with_checkpoint, checkpoint_path, pipeline_runner

    root = Path(__file__).resolve().parents[2]
    spec = next(s for s in expand_runs(load_sweep(root / "sweeps" / "smoke.toml")) if s.id == "rlp_n300_s1_mu1")
    short, full = (dataclasses.replace(spec, options={"max_steps": m}) for m in (400, 800))
    ck = tmp_path / "run.ck"
    cut = pipeline_runner(short, checkpoint=ck)
    assert cut.info["steps"] == 400 and not cut.info["converged"] and ck.exists()
    # what the sweep's start event reports as already spent (the ETA counts it): the cut run's time
    from hardpack.checkpoint import checkpoint_wall_s

    assert 0.0 < checkpoint_wall_s(ck) <= cut.info["wall_time_s"]
    resumed = pipeline_runner(full, checkpoint=ck)
    straight = pipeline_runner(full)
    assert resumed.info["steps"] == straight.info["steps"] == 800
    assert_allclose(resumed.positions, straight.positions, rtol=0, atol=0)
    assert_allclose(resumed.contacts["fn"], straight.contacts["fn"], rtol=0, atol=0)

    damaged = Path(checkpoint_path(tmp_path, full))
    damaged.parent.mkdir(parents=True, exist_ok=True)
    damaged.write_bytes(b"not a checkpoint")
    with pytest.warns(RuntimeWarning, match="could not resume from .*started the run afresh"):
        fresh = _run_with_checkpoint(pipeline_runner, full, tmp_path)
    assert Path(str(damaged) + ".stale").read_bytes() == b"not a checkpoint"
    assert_allclose(fresh.positions, straight.positions, rtol=0, atol=0)


def test_start_event_reports_the_time_a_checkpoint_had_run(tmp_path, client):
    """The ETA counts a resumed run's checkpointed time as spent: the run's start event carries
    its checkpoint's wall_time_s (0 for a run without one)."""
    from compare.sweep.cluster import start_events
    from compare.sweep.runs import checkpoint_path
    from hardpack.checkpoint import write_checkpoint

    cfg = parse_sweep(SWEEP.format(relax="", generator="", retries=0).replace("cheap_runner", "checkpointed_runner"))
    resumed = next(s for s in expand_runs(cfg) if s.id == "rlp_n20_s2_muinf")
    ck = Path(checkpoint_path(tmp_path, resumed))
    ck.parent.mkdir(parents=True)
    write_checkpoint(ck, "relax", {"x": np.zeros(3)}, {"wall_time_s": 4321.5})
    assert sweep(cfg, tmp_path, client).exit_status == 0
    assert not ck.exists()  # the finished run removed its checkpoint
    topics = [t for t in client.get_events() if str(t).startswith("coordinon-sweep-")]
    seen = {}
    for t in topics:
        for rid, starts in start_events(client, t).items():
            seen.setdefault(rid, []).extend(r for _, _, r in starts)
    assert 4321.5 in seen[resumed.id]
    assert all(r == 0.0 for rid, rs in seen.items() if rid != resumed.id for r in rs)


def test_running_runs_get_a_line_from_their_latest_checkpoint(tmp_path, client):
    """Every run_interval each running run of a checkpointing runner gets a line with its step,
    φ and pressure from its checkpoint's header (no line for the LS runs' missing checkpoints
    beyond "no checkpoint yet", none once the runs have ended)."""
    text = SWEEP.format(relax="sleep = 0.8", generator="", retries=0).replace(
        "cheap_runner", "checkpoint_writing_runner"
    )
    stream = io.StringIO()
    res = sweep(parse_sweep(text), tmp_path, client, stream=stream, interval=0.1, run_interval=0.3)
    assert res.exit_status == 0
    out = stream.getvalue()
    lines = [ln for ln in out.splitlines() if " running " in ln and "waiting" not in ln]
    pat = re.compile(
        r"^sweep test: (r[cl]p_n20_s[12]_mu[\w.]+) running \d+:\d\d, step 4 200, phi 0\.50000, P 12\.5 Pa, "
        r"servo, as of 0:00 into the run$"
    )
    matched = [pat.match(ln) for ln in lines]
    assert len(lines) >= 2 and all(m or "no checkpoint yet" in ln for m, ln in zip(matched, lines)), out
    assert sum(m is not None for m in matched) >= 2
    quiet = io.StringIO()
    sweep(parse_sweep(text), tmp_path / "q", client, stream=quiet, progress=False, run_interval=0.3)
    assert quiet.getvalue() == ""


def test_only_makes_the_selected_runs_and_their_ls_packings(tmp_path, client):
    """--only: the matching runs and the LS packing they read; every other run stays pending."""
    from compare.sweep.plan import select_runs

    cfg = config()
    specs = expand_runs(cfg)
    assert [s.id for s in select_runs(specs, ["rcp_n20_s2_mu0.1"])] == ["ls_n20_s2", "rcp_n20_s2_mu0.1"]
    with pytest.raises(ValueError, match=r"--only 'rlp_n20_s9_\*': no run of this sweep"):
        select_runs(specs, ["rlp_n20_s9_*"])
    stream = io.StringIO()
    res = sweep(cfg, tmp_path, client, only=["rcp_n20_s1_*", "*_s2_muinf"], stream=stream)
    assert "--only: 7 of 14 runs selected, 7 of them to do" in stream.getvalue()
    assert re.findall(r"(\d+)/(\d+) done", stream.getvalue())[-1] == ("7", "7")  # not 7/14: the rest is for later
    made = {r["id"] for r in res.rows if r["status"] == "done"}
    assert made == {"ls_n20_s1", "rcp_n20_s1_mu0", "rcp_n20_s1_mu0.1", "rcp_n20_s1_muinf"} | {
        "ls_n20_s2",
        "rcp_n20_s2_muinf",
        "rlp_n20_s2_muinf",
    }
    assert res.exit_status == 0
    assert all(r["status"] == "pending" for r in read_index(tmp_path) if r["id"] not in made)
    assert sorted(p.stem for p in (tmp_path / "packings").glob("*.h5")) == sorted(made)
    # the rest, later, into the same folder: the finished runs are not made again
    res = sweep(cfg, tmp_path, client, resume=True)
    assert res.exit_status == 0 and {r["id"] for r in res.rows if r["resumed"]} == made


class SubmitSpy:
    """A Dask client that records the priority of every submitted run (id -> priority)."""

    def __init__(self, client):
        self._client, self.calls = client, {}

    def submit(self, fn, spec, *args, **kw):
        self.calls[spec.id] = kw["priority"]
        return self._client.submit(fn, spec, *args, **kw)

    def __getattr__(self, name):
        return getattr(self._client, name)


def _starts(markers) -> list:
    """Run ids in the order their markers were written (``<id>@<pid>@<ns>``)."""
    named = [m.name.split("@") for m in markers.iterdir()]
    return [rid for rid, _, ns in sorted(named, key=lambda x: int(x[2]))]


def test_longest_first_starts_the_long_runs_first_with_the_same_results(tmp_path, client, monkeypatch):
    """--order longest with an earlier index's wall times: the long runs start first, the files
    are the plan order's, bit for bit (the order changes when runs start, not what they compute);
    the same wall times are the ETA's prior."""
    import compare.sweep.cluster as cluster

    priors = []

    def eta_spy(*args):
        priors.append(args[4])
        return cluster_eta(*args)

    cluster_eta = cluster.eta
    monkeypatch.setattr(cluster, "eta", eta_spy)
    markers = {k: tmp_path / f"markers-{k}" for k in ("plan", "longest")}
    for m in markers.values():
        m.mkdir()
    long_runs = ["rlp_n20_s2_mu0.1", "rlp_n20_s2_muinf"]  # the plan's last two runs
    costs = tmp_path / "old-index.jsonl"
    specs = expand_runs(config())
    costs.write_text(
        "".join(
            json.dumps({"id": s.id, "kind": s.kind, "n": s.n, "mu": s.mu, "status": "done",
                        "wall_s": 100.0 if s.id in long_runs else 1.0}) + "\n"
            for s in specs
        )
    )  # fmt: skip
    out, submitted = {}, {}
    for order, m in markers.items():
        cfg = config(relax=f"marker_dir = '{m}'\nsleep = 0.05", generator=f"marker_dir = '{m}'")
        stream = io.StringIO()
        spy = SubmitSpy(client)
        res = sweep(cfg, tmp_path / order, spy, order=order, costs=costs if order == "longest" else None,
                    stream=stream, hold=True)  # fmt: skip
        submitted[order] = spy.calls
        assert res.exit_status == 0
        # the ETA's prior: each run's wall time in the costs index, or none without --costs
        assert priors and all(p == ({s.id: 100.0 if s.id in long_runs else 1.0 for s in specs}
                                    if order == "longest" else None) for p in priors)  # fmt: skip
        priors.clear()
        out[order] = {r["id"]: (tmp_path / order / r["path"]).read_bytes() for r in res.rows}
        if order == "longest":
            assert f"order longest: by the wall times of {costs}; first rlp_n20_s2_mu0.1" in stream.getvalue()
    # the Dask priorities: the plan's order, or the two long runs first (then the LS packings, whose
    # RCP runs follow them, then the rest in the plan's order)
    ids = [s.id for s in specs]
    assert [rid for rid, _ in sorted(submitted["plan"].items(), key=lambda x: -x[1])] == ids
    first = sorted(submitted["longest"].items(), key=lambda x: -x[1])
    assert [rid for rid, _ in first[:4]] == ["rlp_n20_s2_mu0.1", "rlp_n20_s2_muinf", "ls_n20_s1", "ls_n20_s2"]
    # and the runs start in that order: with hold the engine submits a run only when a worker is
    # free (else Dask hands every task to some worker at once, and one waits behind another on a
    # busy worker; hold is the default when the sweep makes its own cluster, not for a client given)
    assert sorted(_starts(markers["longest"])[:2]) == long_runs
    assert sorted(_starts(markers["plan"])[-2:]) == long_runs  # (the RCP runs of seed 2 came last before)
    assert out["longest"].keys() == out["plan"].keys()
    # the packing files differ only in their provenance (times, host): compare the arrays
    for rid in out["plan"]:
        a = hardpack.read(tmp_path / "plan" / "packings" / f"{rid}.h5")
        b = hardpack.read(tmp_path / "longest" / "packings" / f"{rid}.h5")
        assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    with pytest.raises(ValueError, match=r"order = \"longest\" needs the runs' expected wall times"):
        sweep(config(), tmp_path / "none", client, order="longest")
    assert not (tmp_path / "none").exists()  # refused before any work


def _subset(seeds, mu):
    text = SWEEP.format(relax="", generator="", retries=0)
    text = text.replace("seeds = [1, 2]", f"seeds = {seeds}").replace('mu = [0, 0.1, "inf"]', f"mu = {mu}")
    return parse_sweep(text)


def test_merge_joins_subset_sweeps_into_the_full_one(tmp_path, client, capsys):
    """Subset files give the full sweep's keys; their runs merge into one index, checked against its plan."""
    from compare.sweep.merge import merge_sweeps

    full = config()
    parts = {"a": _subset([1], '[0, 0.1, "inf"]'), "b": _subset([2], "[0.1]"), "c": _subset([2], '[0, "inf"]')}
    keys = {s.id: s.key for s in expand_runs(full)}
    for name, cfg in parts.items():
        assert all(keys[s.id] == s.key for s in expand_runs(cfg)), name  # a key does not depend on the file
        assert sweep(cfg, tmp_path / name, client).exit_status == 0
    dest = tmp_path / "all"
    res = merge_sweeps(full, dest, [tmp_path / "a", tmp_path / "b" / "index.jsonl"])
    assert len(res.rows) == 14 and len(res.done) == 2 + 6 + 2 and not res.already
    assert sorted(res.copied) == sorted(res.added)
    assert {r["id"] for r in res.pending} == {
        "rcp_n20_s2_mu0",
        "rcp_n20_s2_muinf",
        "rlp_n20_s2_mu0",
        "rlp_n20_s2_muinf",
    }
    src = {r["id"]: r for name in "ab" for r in read_index(tmp_path / name)}
    for r in read_index(dest):
        if r["status"] == "done":
            assert r["key"] == keys[r["id"]] and r["analysis"] == src[r["id"]]["analysis"]
            assert hardpack.read(dest / r["path"]).info["sweep_key"] == keys[r["id"]]
    assert "| 20 | RLP | 0.1 | 2 (2) |" in (dest / "summary.md").read_text()
    # c holds ls_n20_s2 as b does (same key, same bits): counted as already there, not as a conflict
    res = merge_sweeps(full, dest, [tmp_path / "c"])
    assert res.already == ["ls_n20_s2"] and len(res.done) == 14 and not res.pending
    assert [m["added"] for m in json.loads((dest / "sweep.json").read_text())["merges"]][1] == res.added
    # an index kept without its packings keeps its rows (as on docs/paper-sweep-n10000/)
    for p in (dest / "packings").glob("*.h5"):
        p.unlink()
    res = merge_sweeps(full, dest, [])
    assert len(res.done) == 14 and not res.added
    # from the command line: the same, nothing to add
    from hardpack.cli import main

    path = tmp_path / "full.toml"
    path.write_text(SWEEP.format(relax="", generator="", retries=0))
    assert main(["sweep", str(path), "-o", str(dest), "--merge", str(tmp_path / "a"), "-q"]) == 0
    assert "7 already there) into" in capsys.readouterr().out
    # --index-only: the rows, not the files (a folder that keeps only its index)
    rows_only = tmp_path / "rows-only"
    assert main(["sweep", str(path), "-o", str(rows_only), "--merge", str(tmp_path / "a"), "--index-only", "-q"]) == 0
    assert len([r for r in read_index(rows_only) if r["status"] == "done"]) == 7
    assert not (rows_only / "packings").exists()
    assert main(["sweep", str(path), "-o", str(rows_only), "--index-only"]) == 2
    assert "--index-only goes with --merge" in capsys.readouterr().err
    assert main(["sweep", str(path), "-o", str(dest), "--merge", str(tmp_path / "a"), "--only", "*"]) == 2
    assert "--merge runs nothing, so it takes no --only" in capsys.readouterr().err


def test_merge_refuses_rows_that_are_not_this_sweeps(tmp_path, client):
    from compare.sweep.merge import merge_sweeps

    full = config()
    sweep(_subset([1], "[0.1]"), tmp_path / "a", client)
    rows = read_index(tmp_path / "a")

    def source(name, edit):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "index.jsonl").write_text("".join(json.dumps(edit(dict(r))) + "\n" for r in rows))
        return folder

    other_key = source("key", lambda r: dict(r, key="0123456789abcdef") if r["kind"] == "rlp" else r)
    with pytest.raises(ValueError, match=r"rlp_n20_s1_mu0.1 was made with other settings .*key 0123456789abcdef"):
        merge_sweeps(full, tmp_path / "d1", [other_key])
    other_run = source("run", lambda r: dict(r, id=r["id"].replace("n20", "n30")))
    with pytest.raises(ValueError, match=r"run 'ls_n30_s1' is not a run of sweep 'test'"):
        merge_sweeps(full, tmp_path / "d2", [other_run])
    other_phi = source("phi", lambda r: dict(r, analysis=dict(r["analysis"], phi=0.5)) if r["kind"] == "rlp" else r)
    with pytest.raises(ValueError, match=r"rlp_n20_s1_mu0.1 has the plan's key but another result"):
        merge_sweeps(full, tmp_path / "d3", [tmp_path / "a", other_phi])
    with pytest.raises(FileNotFoundError, match="no index.jsonl there"):
        merge_sweeps(full, tmp_path / "d4", [tmp_path / "nowhere"])
    # a refused merge wrote no index
    assert not (tmp_path / "d3" / "index.jsonl").exists()
