"""relax._threads.ThreadTuner: one thread or all, chosen call by call from measured wall time.

The tuner only decides which kernel runs (both give the same bits, tests/relax_tests/test_relax_threads.py);
these tests feed it chosen timings and check its decisions.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from relax._threads import GOMP_SPINCOUNT, ThreadTuner


def _feed(tuner, seconds_per_step, calls, steps=200):
    """Run ``calls`` calls of ``steps`` steps; ``seconds_per_step[threads]`` is the machine's speed."""
    chosen = []
    for _ in range(calls):
        n = tuner.choose()
        chosen.append(n)
        tuner.report(n, seconds_per_step[n] * steps, steps)
    return chosen


def test_keeps_two_threads_where_they_are_faster():
    t = ThreadTuner(2)
    chosen = _feed(t, {1: 1.0e-3, 2: 0.6e-3}, 64)
    assert t.current == 2
    # the first two calls on each count (one untimed, one timed), then a probe every 16th call
    assert chosen[:4] == [2, 2, 1, 1]
    assert chosen.count(1) == 2 + 64 // 16  # the probes: calls 16, 32, 48 and 64


def test_falls_back_to_one_thread_on_a_loaded_machine():
    t = ThreadTuner(2)
    chosen = _feed(t, {1: 1.5e-3, 2: 2.5e-3}, 64)  # the measured 0.6x of a held partner core
    assert t.current == 1
    assert chosen[4:].count(2) == 64 // 16


def test_follows_the_machine_when_a_core_frees_up():
    t = ThreadTuner(2)
    _feed(t, {1: 1.5e-3, 2: 2.5e-3}, 40)
    assert t.current == 1
    _feed(t, {1: 1.5e-3, 2: 0.8e-3}, 40)  # at most two probes to switch back
    assert t.current == 2


def test_first_call_and_short_calls_are_not_timed():
    t = ThreadTuner(2)
    t.report(2, 30.0, 200)  # the first call on 2 threads compiles: not a speed
    t.report(2, 0.1, 200)
    t.report(1, 30.0, 200)
    t.report(1, 0.095, 200)
    assert t.current == 2  # 0.095 is not below 0.9 x 0.1: hysteresis
    t.report(1, 0.0, ThreadTuner.min_steps - 1)  # too short to time
    assert t.mean[1] == pytest.approx(0.095 / 200) and t.current == 2
    assert t.steps == {1: 200 + 200 + ThreadTuner.min_steps - 1, 2: 400}


def test_needs_two_threads():
    with pytest.raises(ValueError, match="threads must be >= 2"):
        ThreadTuner(1)


def test_spin_count_is_set_only_where_the_environment_has_no_policy():
    code = (
        "import os; from relax._threads import numba_threads\n"
        "with numba_threads(1): pass\n"
        "print(os.environ.get('GOMP_SPINCOUNT'), os.environ.get('OMP_WAIT_POLICY'))"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [GOMP_SPINCOUNT, "None"]
    env["OMP_WAIT_POLICY"] = "PASSIVE"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["None", "PASSIVE"]
