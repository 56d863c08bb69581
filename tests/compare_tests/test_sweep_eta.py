"""The sweep's ETA: which finished runs stand in for a waiting or running one."""

import math
from types import SimpleNamespace

import pytest

from compare.sweep.progress import eta, pressure_text, run_line


def spec(kind, n, mu):
    return SimpleNamespace(kind=kind, n=n, mu=mu)


def row(kind, n, mu, wall, status="done"):
    # as in index.jsonl: ∞ written as "inf", LS runs with mu None
    return {"kind": kind, "n": n, "mu": "inf" if mu == math.inf else mu, "wall_s": wall, "status": status}


ROWS = {
    "a": row("ls", 1000, None, 10.0),
    "b": row("ls", 1000, None, 30.0),
    "c": row("rlp", 1000, 0.1, 100.0),
    "d": row("rlp", 1000, 1.0, 1000.0),
    "e": row("rlp", 1000, 1.0, 3000.0, status="unconverged"),
    "f": row("rcp", 1000, 1.0, 50.0),
    "g": row("rlp", 2000, 1.0, 9000.0),
    "h": row("rlp", 1000, 10.0, None, status="pending"),
    "i": row("rlp", 1000, 0.3, 7.0, status="failed"),
}


def test_no_finished_run_gives_no_eta():
    assert eta({"h": ROWS["h"]}, [spec("rlp", 1000, 10.0)], [], 2) is None


@pytest.mark.parametrize(
    ("waiting", "expected"),
    [
        (spec("rlp", 1000, 1.0), 2000.0),  # the same μ (other seeds): their mean, done and unconverged
        (spec("rlp", 1000, 10.0), 2000.0),  # nearest μ is 1, not the mean over 0.1 and 1
        (spec("rlp", 1000, math.inf), 2000.0),  # ∞ lies above every finite μ
        (spec("rlp", 1000, 0.0), 100.0),  # μ = 0 lies below 0.1
        (spec("rlp", 1000, 0.03), 100.0),  # log10 axis: 0.03 is nearer 0.1 than 1
        (spec("ls", 1000, None), 20.0),  # LS: the mean of the LS runs of that N
        (spec("rcp", 2000, 0.1), 50.0),  # no RCP run at N = 2000: the RCP mean
        (spec("ls", 4000, None), 20.0),
    ],
)
def test_estimate_comes_from_the_most_similar_finished_runs(waiting, expected):
    assert eta(ROWS, [waiting], [], 1) == pytest.approx(expected, rel=1e-12)


def test_a_kind_with_no_finished_run_costs_the_overall_mean():
    rows = {k: ROWS[k] for k in ("a", "c")}  # LS 10 s and RLP 100 s
    assert eta(rows, [spec("rcp", 1000, 1.0)], [], 1) == pytest.approx(55.0, rel=1e-12)


def test_running_runs_count_their_remainder_and_the_workers_take_the_waiting_ones():
    waiting = [spec("rlp", 1000, 0.1), spec("ls", 1000, None)]  # 100 and 20 s
    running = [(spec("rlp", 1000, 1.0), 500.0), (spec("rlp", 1000, 0.1), 250.0)]  # 1500 s left, and 0 (not -150)
    # the second worker is free now: it takes both waiting runs (120 s) while the first ends its 1500
    assert eta(ROWS, waiting, running, 2) == pytest.approx(1500.0, rel=1e-12)
    assert eta(ROWS, waiting, [], 0) == pytest.approx(120.0, rel=1e-12)  # no worker yet: as one
    assert eta(ROWS, waiting, [], 1) == pytest.approx(120.0, rel=1e-12)
    # runs past their estimates with nothing waiting: the end is not known (not 0:00)
    assert eta(ROWS, [], [(spec("rlp", 1000, 0.1), 250.0)], 2) is None
    assert eta(ROWS, [], [], 2) == 0.0


def test_the_eta_is_when_the_last_run_ends_not_the_sum_over_the_workers():
    """Greedy list scheduling in the waiting runs' order: while many runs wait the ETA is near the
    sum / workers, at the tail it is the longest run's remainder."""
    rlp = spec("rlp", 1000, 0.1)  # 100 s each
    assert eta(ROWS, [rlp] * 8, [], 2) == pytest.approx(400.0, rel=1e-12)  # 800 s on two workers
    assert eta(ROWS, [rlp] * 3, [], 2) == pytest.approx(200.0, rel=1e-12)  # not 150: one worker runs two
    long = spec("rlp", 1000, 1.0)  # 2000 s
    assert eta(ROWS, [long, rlp], [], 2) == pytest.approx(2000.0, rel=1e-12)  # not (2000 + 100) / 2
    # a free worker takes the next run in the given order: the long one last costs more
    assert eta(ROWS, [rlp, rlp, rlp, long], [], 2) == pytest.approx(2100.0, rel=1e-12)
    assert eta(ROWS, [long, rlp, rlp, rlp], [], 2) == pytest.approx(2000.0, rel=1e-12)


def test_a_prior_scaled_by_this_machines_speed_stands_in_where_it_has_the_run():
    """With --costs: a run's earlier wall time times the geometric median of wall/prior over the
    finished runs (here c: 100/50, d: 1000/500, e: 3000/1000 -> median ratio 2); runs without a
    prior keep the nearest-μ rule."""
    prior = {"c": 50.0, "d": 500.0, "e": 1000.0, "x": 30.0, "y": None}
    x = SimpleNamespace(id="x", kind="rlp", n=1000, mu=1.0)
    y = SimpleNamespace(id="y", kind="rlp", n=1000, mu=1.0)
    assert eta(ROWS, [x], [], 1, prior) == pytest.approx(60.0, rel=1e-12)
    assert eta(ROWS, [y], [], 1, prior) == pytest.approx(2000.0, rel=1e-12)  # the same-μ mean, as without
    assert eta(ROWS, [x], [(y, 500.0)], 2, prior) == pytest.approx(1500.0, rel=1e-12)  # y: 2000 - 500 left
    assert eta(ROWS, [x, x], [(y, 1950.0)], 1, prior) == pytest.approx(170.0, rel=1e-12)


def test_the_speed_is_a_median_so_one_odd_run_does_not_set_it():
    rows = {k: row("rlp", 1000, 1.0, w) for k, w in (("p", 10.0), ("q", 40.0), ("r", 1e5))}
    prior = {"p": 10.0, "q": 10.0, "r": 10.0, "x": 100.0}  # ratios 1, 4 and 10⁴
    assert eta(rows, [SimpleNamespace(id="x", kind="rlp", n=1000, mu=1.0)], [], 1, prior) == pytest.approx(400.0)


def test_a_prior_gives_an_eta_before_any_run_has_finished():
    prior = {"x": 30.0, "z": 70.0}
    waiting = [SimpleNamespace(id=k, kind="rlp", n=1000, mu=1.0) for k in ("x", "z")]
    pending = {"h": ROWS["h"]}
    assert eta(pending, waiting, [], 2, prior) == pytest.approx(70.0, rel=1e-12)  # speed 1 until a run ends
    # a run that has no prior, and nothing finished to stand in: no ETA yet
    assert eta(pending, [*waiting, SimpleNamespace(id="w", kind="rlp", n=1000, mu=1.0)], [], 2, prior) is None


def test_a_running_runs_line_says_where_it_is_from_its_checkpoint_header():
    head = {"stage": "relax", "steps": 1234600, "phi": 0.612345678, "pressure_pa": 10023.4,
            "compression": {"stage": "servo"}, "wall_time_s": 3725.0}  # fmt: skip
    assert run_line("rlp_n10000_s3_mu0", 3790.0, head) == (
        "rlp_n10000_s3_mu0 running 1:03:10, step 1 234 600, phi 0.61235, P 10.02 kPa, servo, as of 1:02:05 into the run"
    )
    ls = {"stage": "ls", "collisions": 20000000, "wall_time_s": 12.0}
    assert (
        run_line("ls_n10000_s1", 14.0, ls)
        == "ls_n10000_s1 running 0:14, 20 000 000 collisions, as of 0:12 into the run"
    )
    assert run_line("rcp_n20_s1_mu0", 3.0, None) == "rcp_n20_s1_mu0 running 0:03, no checkpoint yet"


@pytest.mark.parametrize(
    ("p", "text"), [(12.5, "12.5 Pa"), (9998.0, "9.998 kPa"), (1e4, "10 kPa"), (1.0023e6, "1.002 MPa"), (0.0, "0 Pa")]
)
def test_pressures_read_in_pa_kpa_or_mpa(p, text):
    assert pressure_text(p) == text
