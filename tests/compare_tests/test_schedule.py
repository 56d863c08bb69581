"""The sweep's queue order and its replayed wall time (compare.sweep.schedule), without Dask."""

import json

import numpy as np
import pytest

from compare.sweep import parse_sweep
from compare.sweep.config import SweepFileError
from compare.sweep.plan import RunSpec, expand_runs
from compare.sweep.schedule import bottom_levels, estimate, priorities, read_costs, run_costs


def spec(rid, kind="rlp", depends=(), n=100, seed=1, mu=1.0):
    return RunSpec(
        id=rid, kind=kind, n=n, seed=seed, mu=None if kind == "ls" else mu, mu_value=mu, depends=tuple(depends),
        scene=None, options={}, key=rid,
    )  # fmt: skip


def small_plan():
    """An LS packing with two short RCP runs on it, then two long RLP runs (the plan's order)."""
    specs = [
        spec("ls", "ls"),
        spec("rcp1", "rcp", ["ls"]),
        spec("rcp2", "rcp", ["ls"]),
        spec("rlpA"),
        spec("rlpB"),
    ]
    costs = {"ls": 1.0, "rcp1": 1.0, "rcp2": 1.0, "rlpA": 4.0, "rlpB": 4.0}
    return specs, costs


def test_two_workers_by_hand():
    """Worked out on paper. Plan order: worker 1 takes ls, rcp1, rcp2, then rlpB at t = 3 (ends 7);
    worker 2 rlpA (0-4). Longest first: rlpA and rlpB at 0, ls 4-5, the two RCP runs 5-6."""
    specs, costs = small_plan()
    plan = estimate(specs, costs, 2, "plan")
    assert plan.wall_s == 7.0
    assert plan.start == {"ls": 0.0, "rlpA": 0.0, "rcp1": 1.0, "rcp2": 2.0, "rlpB": 3.0}
    longest = estimate(specs, costs, 2, "longest")
    assert longest.wall_s == 6.0
    assert longest.start == {"rlpA": 0.0, "rlpB": 0.0, "ls": 4.0, "rcp1": 5.0, "rcp2": 5.0}
    assert longest.busy_s == 11.0 and longest.longest_s == 4.0
    assert longest.efficiency == pytest.approx(11.0 / 12.0)
    # one worker: every order ends at the sum; enough workers: at the longest chain
    assert estimate(specs, costs, 1, "plan").wall_s == estimate(specs, costs, 1, "longest").wall_s == 11.0
    assert estimate(specs, costs, 5, "plan").wall_s == 4.0
    # finished runs cost nothing and free their dependents
    assert estimate(specs, costs, 2, "longest", done={"ls", "rlpA"}).wall_s == 4.0


def test_bottom_levels_add_the_longest_chain_below():
    specs, costs = small_plan()
    specs.append(spec("rcp3", "rcp", ["rcp1"]))  # a chain ls -> rcp1 -> rcp3
    costs["rcp3"] = 2.5
    level = bottom_levels(specs, costs)
    assert level == {"ls": 4.5, "rcp1": 3.5, "rcp2": 1.0, "rcp3": 2.5, "rlpA": 4.0, "rlpB": 4.0}
    # the unknown cost is taken as the largest known one, so that the run is not left for last
    costs.pop("rlpB")
    assert bottom_levels(specs, costs)["rlpB"] == 4.0


@pytest.mark.parametrize("seed", range(6))
def test_list_schedule_between_the_lower_bound_and_grahams_bound(seed):
    """Any list schedule on W workers ends at or after max(busy / W, longest chain) and at or
    before busy / W + (1 - 1/W) × longest chain (Graham 1969). Random plans: LS packings with RCP
    children, free RLP runs, costs over three decades."""
    rng = np.random.default_rng(seed)
    specs = []
    for k in range(rng.integers(1, 4)):
        specs.append(spec(f"ls{k}", "ls"))
        specs += [spec(f"rcp{k}_{j}", "rcp", [f"ls{k}"]) for j in range(rng.integers(0, 6))]
    specs += [spec(f"rlp{j}") for j in range(rng.integers(1, 12))]
    costs = {s.id: float(10 ** rng.uniform(0, 3)) for s in specs}
    for w in (1, 2, 3, 8):
        for order in ("plan", "longest"):
            e = estimate(specs, costs, w, order)
            low = max(e.busy_s / w, e.longest_s)
            assert low * (1 - 1e-12) <= e.wall_s <= e.busy_s / w + (1 - 1 / w) * e.longest_s + 1e-9
            # every run ran once, after its dependencies ended
            assert set(e.start) == {s.id for s in specs}
            for s in specs:
                assert e.end[s.id] == pytest.approx(e.start[s.id] + costs[s.id])
                assert all(e.start[s.id] >= e.end[d] for d in s.depends)
            # no more than w runs at any start time
            for t in e.start.values():
                assert sum(e.start[i] <= t < e.end[i] for i in e.start) <= w


def test_priorities_and_their_errors():
    specs, costs = small_plan()
    assert priorities(specs, specs, "plan") == {"ls": 5, "rcp1": 4, "rcp2": 3, "rlpA": 2, "rlpB": 1}
    # longest path first; ties keep the plan's order
    assert priorities(specs, specs, "longest", costs) == {"rlpA": 5, "rlpB": 4, "ls": 3, "rcp1": 2, "rcp2": 1}
    with pytest.raises(ValueError, match=r"order = \"longest\" needs the runs' expected wall times: give costs"):
        priorities(specs, specs, "longest")
    with pytest.raises(ValueError, match=r"order: expected one of \['plan', 'longest'\], got 'random'"):
        priorities(specs, specs, "random")
    with pytest.raises(ValueError, match=r"workers: expected an integer >= 1, got 0"):
        estimate(specs, costs, 0)


SWEEP = """
[sweep]
name = "sched"
n = [20]
seeds = [1, 2]
mu = [0, "inf"]
runner = "test_sweep:cheap_runner"
[analysis]
report = false
"""


def test_run_costs_by_id_then_other_seeds_then_other_n(tmp_path):
    specs = expand_runs(parse_sweep(SWEEP, check_targets=False))
    rows = [
        {"id": "rlp_n20_s1_mu0", "kind": "rlp", "n": 20, "mu": 0.0, "status": "done", "wall_s": 10.0},
        {"id": "rlp_n20_s3_mu0", "kind": "rlp", "n": 20, "mu": 0.0, "status": "done", "wall_s": 30.0},
        {"id": "rlp_n10_s1_muinf", "kind": "rlp", "n": 10, "mu": "inf", "status": "unconverged", "wall_s": 7.0},
        {"id": "rcp_n20_s1_mu0", "kind": "rcp", "n": 20, "mu": 0.0, "status": "pending", "wall_s": None},
        {"id": "ls_n20_s2", "kind": "ls", "n": 20, "mu": None, "status": "failed", "wall_s": 99.0},
    ]
    index = tmp_path / "index.jsonl"
    index.write_text("".join(json.dumps(r) + "\n" for r in rows))
    kept = read_costs(tmp_path)  # a folder or its index file
    assert [r["id"] for r in kept] == ["rlp_n20_s1_mu0", "rlp_n20_s3_mu0", "rlp_n10_s1_muinf"]
    c = run_costs(specs, read_costs(index))
    assert c["rlp_n20_s1_mu0"] == 10.0  # its own row
    assert c["rlp_n20_s2_mu0"] == 20.0  # the mean of the other seeds at this N and μ
    assert c["rlp_n20_s2_muinf"] == 14.0  # N = 10's time × 20/10
    assert c["rcp_n20_s1_mu0"] is None and c["ls_n20_s2"] is None  # no finished row to go by
    with pytest.raises(
        FileNotFoundError, match=r"costs .*nothing: no index.jsonl there; give a sweep's output folder or its"
    ):
        read_costs(tmp_path / "nothing")


def test_sweep_file_order_and_costs(tmp_path):
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "index.jsonl").write_text("")
    ok = parse_sweep(SWEEP + '[dask]\norder = "longest"\ncosts = "old"\n', tmp_path / "s.toml", check_targets=False)
    assert ok.dask["order"] == "longest" and ok.dask["costs"] == str(tmp_path / "old")  # relative to the file
    assert parse_sweep(SWEEP, check_targets=False).dask["order"] == "plan"
    with pytest.raises(SweepFileError, match=r"line 11: \[dask\] order: \"longest\" needs the runs' expected wall"):
        parse_sweep(SWEEP + '[dask]\norder = "longest"\n', check_targets=False)
    with pytest.raises(SweepFileError, match=r"\[dask\] order: expected \"plan\" .* or \"longest\" .*got 'fast'"):
        parse_sweep(SWEEP + '[dask]\norder = "fast"\n', check_targets=False)
    with pytest.raises(SweepFileError, match=r"\[dask\] costs: '.*gone' does not exist; give an earlier sweep's"):
        parse_sweep(SWEEP + '[dask]\ncosts = "gone"\n', tmp_path / "s.toml")


def test_cli_estimate_prints_both_orders(tmp_path, capsys):
    from hardpack.cli import main

    sweep_file = tmp_path / "s.toml"
    rows = [{"id": s.id, "kind": s.kind, "n": 20, "mu": s.mu, "status": "done", "wall_s": 3600.0}
            for s in expand_runs(parse_sweep(SWEEP, check_targets=False))]  # fmt: skip
    rows[-1]["wall_s"] = 4 * 3600.0
    (tmp_path / "index.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    sweep_file.write_text(SWEEP)
    assert main(["sweep", str(sweep_file), "--estimate", "--costs", str(tmp_path), "--workers", "2"]) == 0
    out = capsys.readouterr().out
    # 2 LS (1 h), 4 RCP (1 h), 3 RLP of 1 h and one of 4 h: 13 h of work; longest chain 4 h
    assert "10 runs; wall times from" in out and "10 by run id, 0 from other seeds or N, 0 unknown" in out
    # plan order: the 4-h run (the plan's last) starts at 4 h, after eight 1-h runs on two workers, and
    # ends at 8 h; longest first: it runs from 0 while the other worker does 4 of the 1-h runs, and the
    # last 5 share both workers from 4 h on, ending at 7 h; the bound is 13 h / 2
    assert "2 | 8.00 | 7.00 | 6.50" in out
    assert "what is left" not in out  # no output folder yet
    # an output folder whose index has the 4-h run finished: what is left is nine 1-h runs, 5 rounds
    # of two workers in either order (the LS packings first), against the bound 9 h / 2
    outdir = tmp_path / "out"
    outdir.mkdir()
    left = [dict(r, status="done" if r is rows[-1] else "pending") for r in rows]
    (outdir / "index.jsonl").write_text("".join(json.dumps(r) + "\n" for r in left))
    args = ["sweep", str(sweep_file), "--estimate", "--costs", str(tmp_path), "--workers", "2", "-o", str(outdir)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"what is left: 9 of 10 runs (1 finished in {outdir})" in out
    assert out.split("what is left")[1].strip().endswith("2 | 5.00 | 5.00 | 4.50")
    assert main(["sweep", str(sweep_file), "--estimate"]) != 0
    assert "error: --estimate needs the runs' wall times: give --costs" in capsys.readouterr().err
