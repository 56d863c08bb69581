"""The sweep file: validation errors name key, allowed values and line; runs expand with stable ids."""

import math
import re
from pathlib import Path

import pytest

from compare.sweep import DEFAULT_MU_INF, SweepFileError, expand_runs, load_sweep, mu_label, parse_sweep, resolve_runner

ROOT = Path(__file__).resolve().parents[2]
CHEAP = "compare.sweep.config:mu_label"  # any importable callable stands in for a runner while parsing


def minimal(extra: str = "", runner: str = CHEAP) -> str:
    return f"""
[sweep]
name = "t"
n = [100, 200]
seeds = [1, 2]
mu = [0, 0.1, "inf"]
runner = "{runner}"
{extra}
"""


def test_minimal_file_and_defaults():
    cfg = parse_sweep(minimal())
    assert cfg.n == (100, 200) and cfg.seeds == (1, 2)
    assert cfg.mu[:2] == (0.0, 0.1) and math.isinf(cfg.mu[2])
    assert cfg.mu_inf == DEFAULT_MU_INF and cfg.mu_value(math.inf) == DEFAULT_MU_INF
    assert cfg.protocols == ("rcp", "rlp")
    assert cfg.output == Path("runs") / "t"
    assert cfg.dask == {
        "workers": "auto",
        "cores_per_worker": 1,
        "threads_per_worker": 1,
        "retries": 1,
        "allowed_failures": 3,
        "scheduler": "",
        "memory_limit": "auto",
        "order": "plan",
        "costs": "",
    }
    assert cfg.analysis and cfg.report and not cfg.allow_unconverged
    assert cfg.to_dict()["mu"] == [0.0, 0.1, "inf"]


def test_scalar_n_and_seed_accepted():
    cfg = parse_sweep(minimal().replace("n = [100, 200]", "n = 300").replace("seeds = [1, 2]", "seeds = 7"))
    assert cfg.n == (300,) and cfg.seeds == (7,)


def _raises(text, *patterns):
    with pytest.raises(SweepFileError) as info:
        parse_sweep(text, "x.toml")
    msg = str(info.value)
    for p in patterns:
        assert re.search(p, msg), f"{p!r} not in {msg!r}"
    return msg


def test_unknown_key_names_line_and_allowed_keys():
    text = minimal("mus = [1]")
    line = text.splitlines().index("mus = [1]") + 1
    _raises(text, rf"x\.toml, line {line}", r"\[sweep\] mus", "unknown key", "allowed keys: .*'mu'")


def test_unknown_table():
    text = minimal("[relaxx]\nrcp_scene = 'a'")
    line = text.splitlines().index("[relaxx]") + 1
    _raises(text, rf"line {line}", r"\[relaxx\]", "unknown table", "allowed tables")


def test_wrong_types_name_key_expected_and_line():
    text = minimal().replace("n = [100, 200]", 'n = ["100"]')
    line = text.splitlines().index('n = ["100"]') + 1
    _raises(text, rf"line {line}", r"\[sweep\] n", "expected integer >= 2", "'100'")
    _raises(minimal("[dask]\nworkers = 0"), r"\[dask\] workers", "expected integer >= 1", "got 0")
    _raises(minimal("[dask]\nworkers = 'all'"), r"\[dask\] workers", 'expected integer >= 1 or "auto"', "'all'")
    _raises(minimal("[dask]\ncores_per_worker = 0"), r"\[dask\] cores_per_worker", "expected integer >= 1")
    _raises(minimal("[dask]\nretries = 1.5"), r"\[dask\] retries")
    _raises(minimal("[analysis]\nreport = 'yes'"), r"\[analysis\] report", "boolean")
    _raises(minimal("mu_inf = -1"), r"\[sweep\] mu_inf", "finite number > 0")
    _raises(minimal("[dask]\nscheduler = 'host:8786'"), r"\[dask\] scheduler", "tcp://host:8786")


def test_mu_values_checked():
    _raises(minimal().replace('mu = [0, 0.1, "inf"]', "mu = [0, -0.1]"), r"\[sweep\] mu", ">= 0", "-0.1")
    _raises(minimal().replace('mu = [0, 0.1, "inf"]', 'mu = [0, "huge"]'), r"\[sweep\] mu", '"inf"', "huge")
    _raises(minimal().replace('mu = [0, 0.1, "inf"]', "mu = [0.1, 0.1000000001]"), "appear twice")
    _raises(minimal().replace('mu = [0, 0.1, "inf"]', "mu = []"), "must not be empty")
    _raises(minimal().replace("n = [100, 200]", "n = [1]"), r"\[sweep\] n", "got 1")
    _raises(minimal().replace("seeds = [1, 2]", "seeds = [1, 1]"), "duplicate")


def test_protocols_and_required_keys():
    _raises(minimal("protocols = ['rcp', 'jammed']"), r"\[sweep\] protocols", r"\['rcp', 'rlp'\]", "jammed")
    _raises("[sweep]\nn = 10\nseeds = 1\n", r"\[sweep\] mu", "required key is missing")
    _raises("[sweep\nn=1", "not valid TOML")


def test_runner_must_import():
    _raises(minimal(runner="no_such_module_xyz:run"), r"\[sweep\] runner", "cannot import", "no_such_module_xyz")
    _raises(minimal(runner="compare.sweep.config:no_such_function"), r"\[sweep\] runner", "no function")
    _raises(minimal(runner="just_a_name"), r"\[sweep\] runner", "package.module:function")
    assert resolve_runner(CHEAP) is mu_label


def test_default_runner_needs_existing_scenes(tmp_path):
    text = minimal(runner="compare.sweep:pipeline_runner")
    _raises(text, r"\[relax\] rcp_scene", "no scene is given", "scenes/rcp-line.toml")
    (tmp_path / "rcp.toml").write_text("# scene\n")
    sweep = tmp_path / "s.toml"
    sweep.write_text(text + "\n[relax]\nrcp_scene = 'rcp.toml'\nrlp_scene = 'missing.toml'\n")
    with pytest.raises(SweepFileError, match=r"\[relax\] rlp_scene: scene file .*missing.toml.* does not exist"):
        load_sweep(sweep)
    cfg = load_sweep(sweep, check_targets=False)
    assert cfg.rcp_scene == (tmp_path / "rcp.toml").resolve()  # relative to the sweep file


def test_generator_keywords_checked_against_hardpack_generate(tmp_path):
    scene = ROOT / "scenes" / "rcp-line.toml"
    text = minimal(
        f"protocols = ['rcp']\n[relax]\nrcp_scene = '{scene}'\n[generator]\ngrowth_rte = 0.1",
        runner="compare.sweep:pipeline_runner",
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(
        SweepFileError, match=r"\[generator\] growth_rte.*not an argument of hardpack.generator.generate"
    ):
        load_sweep(path)
    path.write_text(text.replace("growth_rte = 0.1", "seed = 3"))
    with pytest.raises(SweepFileError, match="the sweep sets it per run"):
        load_sweep(path)


def test_scenes_are_read_with_relax(tmp_path):
    rcp, rlp = ROOT / "scenes" / "rcp-line.toml", ROOT / "scenes" / "rlp-line.toml"
    path = tmp_path / "s.toml"
    base = minimal("[relax]\nrcp_scene = '{}'\nrlp_scene = '{}'", runner="compare.sweep:pipeline_runner")
    path.write_text(base.format(rcp, rlp))
    assert load_sweep(path).rlp_scene == rlp
    path.write_text(base.format(rlp, rlp))  # the RLP scene given as the RCP one
    with pytest.raises(SweepFileError, match=r"\[relax\] rcp_scene: scene .* has protocol 'rlp', expected 'rcp'"):
        load_sweep(path)
    bad = tmp_path / "bad.toml"
    bad.write_text(rlp.read_text().replace("[scene]", "[scene]\ncolour = 1"))
    path.write_text(base.format(rcp, bad))
    with pytest.raises(SweepFileError, match=r"\[relax\] rlp_scene: the scene is invalid: .*colour"):
        load_sweep(path)


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no such sweep file"):
        load_sweep("/nonexistent/sweep.toml")


def test_mu_label():
    assert [mu_label(m) for m in (0.0, 1e-3, 0.01, 0.3, 1.0, 10.0, math.inf)] == [
        "0",
        "0.001",
        "0.01",
        "0.3",
        "1",
        "10",
        "inf",
    ]


def test_expand_runs_ids_dependencies_and_counts():
    cfg = parse_sweep(minimal())
    runs = expand_runs(cfg)
    n_ls = len(cfg.n) * len(cfg.seeds)
    assert len(runs) == n_ls + len(cfg.n) * len(cfg.seeds) * 2 * len(cfg.mu)
    ids = [r.id for r in runs]
    assert len(set(ids)) == len(ids)
    assert ids[:n_ls] == ["ls_n100_s1", "ls_n100_s2", "ls_n200_s1", "ls_n200_s2"]
    byid = {r.id: r for r in runs}
    rcp = byid["rcp_n200_s2_mu0.1"]
    assert rcp.depends == ("ls_n200_s2",) and rcp.mu == 0.1 and rcp.mu_value == 0.1 and rcp.n == 200
    inf = byid["rlp_n100_s1_muinf"]
    assert inf.depends == () and math.isinf(inf.mu) and inf.mu_value == DEFAULT_MU_INF
    # every dependency comes before its dependent
    pos = {rid: k for k, rid in enumerate(ids)}
    assert all(pos[d] < pos[r.id] for r in runs for d in r.depends)
    # stable: a second expansion gives the same ids and keys
    assert [(r.id, r.key) for r in expand_runs(parse_sweep(minimal()))] == [(r.id, r.key) for r in runs]


def test_rlp_only_has_no_ls_runs():
    runs = expand_runs(parse_sweep(minimal("protocols = ['rlp']")))
    assert all(r.kind == "rlp" for r in runs) and len(runs) == 2 * 2 * 3


def test_keys_follow_settings(tmp_path):
    base = {r.id: r.key for r in expand_runs(parse_sweep(minimal()))}
    gen = {r.id: r.key for r in expand_runs(parse_sweep(minimal("[generator]\ngrowth_rate = 0.5")))}
    # generator settings change the LS runs and the RCP runs built on them, not RLP
    assert gen["ls_n100_s1"] != base["ls_n100_s1"]
    assert gen["rcp_n100_s1_mu0"] != base["rcp_n100_s1_mu0"]
    assert gen["rlp_n100_s1_mu0"] == base["rlp_n100_s1_mu0"]
    # a scene file's content is part of the key
    scene = tmp_path / "rlp.toml"
    scene.write_text("a = 1\n")
    path = tmp_path / "s.toml"
    path.write_text(minimal("[relax]\nrlp_scene = 'rlp.toml'"))
    k1 = {r.id: r.key for r in expand_runs(load_sweep(path))}
    scene.write_text("a = 2\n")
    k2 = {r.id: r.key for r in expand_runs(load_sweep(path))}
    assert k1["rlp_n100_s1_mu0"] != k2["rlp_n100_s1_mu0"] and k1["rcp_n100_s1_mu0"] == k2["rcp_n100_s1_mu0"]


def test_generator_packing_is_parsed_relative_to_the_sweep_file(tmp_path):
    import hardpack

    (tmp_path / "data").mkdir()
    packing = tmp_path / "data" / "ls.h5"
    shipped = hardpack.read(ROOT / "data_small" / "ls_n300_s1.h5")
    shipped.write(packing)  # read by the parser (N, NaN, overlaps) and copied by the run
    path = tmp_path / "sweeps" / "s.toml"
    path.parent.mkdir()
    one = (
        minimal("[generator]\npacking = '../data/ls.h5'")
        .replace("n = [100, 200]", "n = [300]")
        .replace("seeds = [1, 2]", "seeds = [1]")
    )
    path.write_text(one)
    cfg = load_sweep(path)
    assert cfg.packing == packing.resolve() and cfg.generator == {}
    assert cfg.to_dict()["packing"] == str(packing.resolve())
    runs = {r.id: r for r in expand_runs(cfg)}
    ls = runs["ls_n300_s1"]
    assert ls.kind == "ls" and ls.source == str(packing.resolve()) and ls.options == {}
    assert runs["rcp_n300_s1_mu0.1"].depends == ("ls_n300_s1",)
    # the key follows the file's content (for the LS run and the RCP runs on it), not the RLP runs
    shipped.info["edited"] = True
    shipped.write(packing)  # another file of the same N
    changed = {r.id: r for r in expand_runs(load_sweep(path))}
    assert changed["ls_n300_s1"].key != ls.key
    assert changed["rcp_n300_s1_mu0"].key != runs["rcp_n300_s1_mu0"].key
    assert changed["rlp_n300_s1_mu0"].key == runs["rlp_n300_s1_mu0"].key
    # and differs from generating the packing
    generated = {r.id: r for r in expand_runs(parse_sweep(one.replace("packing = '../data/ls.h5'", "")))}
    assert generated["ls_n300_s1"].key != ls.key and generated["ls_n300_s1"].source is None


def test_generator_packing_errors_name_the_field(tmp_path):
    (tmp_path / "ls.h5").write_bytes(b"x")
    single = minimal().replace("n = [100, 200]", "n = [300]").replace("seeds = [1, 2]", "seeds = [1]")

    def check(text, *patterns):
        path = tmp_path / "s.toml"
        path.write_text(text)
        with pytest.raises(SweepFileError) as info:
            load_sweep(path)
        msg = str(info.value)
        line = text.splitlines().index(next(ln for ln in text.splitlines() if ln.startswith("packing"))) + 1
        for p in (rf"s\.toml, line {line}", r"\[generator\] packing", *patterns):
            assert re.search(p, msg), f"{p!r} not in {msg!r}"

    # two seeds (and two N): one file cannot be every (N, seed)
    check(
        minimal("[generator]\npacking = 'ls.h5'"),
        r"n = \[100, 200\]",
        r"seeds = \[1, 2\]",
        "single N and a single seed",
        "remove packing",
    )
    check(
        single.replace("seeds = [1]", "seeds = [1, 2]") + "[generator]\npacking = 'ls.h5'",
        r"seeds = \[1, 2\]",
        "single N and a single seed",
    )
    # other generator keys beside it
    check(
        single + "[generator]\ngrowth_rate = 0.02\npacking = 'ls.h5'\nstop_pressure = 1e12",
        r"\['growth_rate', 'stop_pressure'\]",
        "remove those keys",
    )
    # a missing file: the resolved path
    check(
        single + "[generator]\npacking = 'nope/ls.h5'",
        re.escape(str((tmp_path / "nope" / "ls.h5").resolve())),
        "does not exist",
    )
    check(single + "[generator]\npacking = 3", "expected a string")


@pytest.mark.parametrize("name", ["paper.toml", "paper-small.toml", "smoke.toml", "paper-rolling.toml"])
def test_shipped_sweep_files_parse(name):
    path = ROOT / "sweeps" / name
    cfg = load_sweep(path, check_targets=False)
    if name == "paper-rolling.toml":  # the RLP line alone, with the rolling-spring scene
        assert cfg.protocols == ("rlp",) and Path(cfg.rlp_scene).name == "rlp-line-rolling.toml"
        return
    assert set(cfg.protocols) == {"rcp", "rlp"}
    if name == "smoke.toml":  # reads the shipped packing instead of generating one
        assert cfg.packing == ROOT / "data_small" / "ls_n300_s1.h5" and cfg.generator == {}
    if name == "paper.toml":
        assert cfg.packing is None and cfg.generator
        assert cfg.n == (2000,)
        assert cfg.mu[:-1] == (0.0, 1e-3, 1e-2, 0.1, 0.3, 1.0, 10.0) and math.isinf(cfg.mu[-1])


def test_relax_options_checked_against_relax_driver_run(tmp_path):
    """relax.run takes **kwargs; the keys are checked against relax.driver.run at load time, not on
    every worker (a TypeError per run before)."""
    import inspect

    import relax.driver

    rcp, rlp = ROOT / "scenes" / "rcp-line.toml", ROOT / "scenes" / "rlp-line.toml"
    text = minimal(
        f"[relax]\nrcp_scene = '{rcp}'\nrlp_scene = '{rlp}'\noptions = {{max_stepz = 10}}",
        runner="compare.sweep:pipeline_runner",
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    line = text.splitlines().index("options = {max_stepz = 10}") + 1
    with pytest.raises(SweepFileError) as info:
        load_sweep(path)
    msg = str(info.value)
    assert f"s.toml, line {line}: [relax] options" in msg
    assert "'options.max_stepz' is not an argument of relax.driver.run" in msg and "'max_steps'" in msg
    allowed = set(inspect.signature(relax.driver.run).parameters) - {"scene", "packing", "mu", "progress"}
    assert all(repr(k) in msg for k in allowed)
    path.write_text(text.replace("max_stepz", "mu"))  # set by the sweep per run
    with pytest.raises(SweepFileError, match="the sweep sets it per run"):
        load_sweep(path)
    path.write_text(text.replace("max_stepz", "max_steps"))
    assert load_sweep(path).relax_options == {"max_steps": 10}


def test_generator_packing_is_read_at_load_time(tmp_path):
    """A truncated, NaN, overlapping or wrong-N [generator] packing stops the sweep when it is loaded."""
    import h5py
    import numpy as np

    import hardpack

    shipped = ROOT / "data_small" / "ls_n300_s1.h5"
    single = minimal().replace("n = [100, 200]", "n = [300]").replace("seeds = [1, 2]", "seeds = [1]")
    path = tmp_path / "s.toml"
    path.write_text(single + "[generator]\npacking = 'ls.h5'\n")
    line = path.read_text().splitlines().index("packing = 'ls.h5'") + 1
    target = tmp_path / "ls.h5"

    def refused(*patterns):
        with pytest.raises(SweepFileError) as info:
            load_sweep(path)
        msg = str(info.value)
        for p in (rf"s\.toml, line {line}: \[generator\] packing", re.escape(str(target)), *patterns):
            assert re.search(p, msg), f"{p!r} not in {msg!r}"

    data = shipped.read_bytes()
    target.write_bytes(data[: len(data) // 2])  # truncated
    refused("cannot be used", "not an HDF5 file")
    target.write_bytes(data)
    with h5py.File(target, "a") as f:
        f["particles/position"][5, 1] = np.nan  # NaN coordinate
    refused("cannot be used", "particle 5 has a non-finite coordinate")
    p = hardpack.read(shipped)
    hardpack.Packing(p.positions[:200], p.radii[:200], p.box).write(target)  # wrong N
    refused("holds N = 200 spheres but the sweep has n = 300")
    pos = p.positions.copy()
    pos[1] = pos[0] + [0.3, 0.0, 0.0]  # 70 % overlap
    hardpack.Packing(pos, p.radii, p.box).write(target)
    refused("spheres 0 and 1 overlap by 0.7")
    p.write(target)
    assert load_sweep(path).packing == target.resolve()


@pytest.mark.parametrize(
    ("dask", "cores", "expected"),
    [
        ("", 2, (2, 1)),  # the defaults: one worker per core
        ("cores_per_worker = 2", 2, (1, 2)),  # one large run on the whole machine
        ("cores_per_worker = 4", 16, (4, 4)),
        ("cores_per_worker = 4", 2, (1, 4)),  # at least one worker
        ("workers = 3\ncores_per_worker = 2", 16, (3, 2)),  # a number given is kept
    ],
)
def test_workers_times_cores_per_worker_is_the_machine(monkeypatch, dask, cores, expected):
    from compare.sweep import cluster
    from relax import _threads

    monkeypatch.setattr(_threads, "available_cores", lambda: cores)
    cfg = parse_sweep(minimal("[dask]\n" + dask))
    assert cluster.local_workers(cfg) == expected
    assert cluster.local_workers(cfg, workers=5) == (5, expected[1])  # --workers overrides
    env = cluster.worker_env(expected[1])
    assert env["NUMBA_NUM_THREADS"] == str(expected[1]) and env["OMP_NUM_THREADS"] == "1"
