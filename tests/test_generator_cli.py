"""``coordinon generate``: progress, stop reason, checkpoint/resume after Ctrl-C and kill -9."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hardpack
from hardpack._ls_state import load_state

ROOT = Path(__file__).resolve().parents[1]


def start(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "hardpack", "generate", *args], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(path, newer_than=0.0, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and path.stat().st_mtime > newer_than:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not appear within {timeout} s")


def test_generate_small_and_stop_reason(tmp_path):
    p = start(["--n", "200", "--seed", "3", "--growth-rate", "0.05", "-o", "small.h5"], tmp_path)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert "stopped: pressure" in err
    pk = hardpack.read(tmp_path / "small.h5")
    assert pk.n == 200 and pk.info["seed"] == 3 and pk.info["stop_reason"] == "pressure"
    assert not (tmp_path / "small.h5.ckpt.h5").exists()          # removed after success


def test_bad_arguments_exit_2(tmp_path):
    p = start(["--n", "1", "-o", "x.h5"], tmp_path)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "n:" in err
    assert not (tmp_path / "x.h5").exists()


def test_kill_then_ctrl_c_then_resume(tmp_path):
    out = tmp_path / "jam.h5"
    ckpt = tmp_path / "jam.h5.ckpt.h5"
    # growth rate 0.01: about 10 s of work, so that the kill and the Ctrl-C land mid-run
    args = ["--n", "2000", "--seed", "1", "--growth-rate", "0.01", "--checkpoint-interval", "0.3", "-o", "jam.h5"]
    # 1. kill -9 after the first checkpoint: no output, a complete checkpoint
    p = start(args, tmp_path)
    wait_for(ckpt)
    time.sleep(0.5)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    assert not out.exists()
    c1 = load_state(ckpt).collisions
    # 2. resume, then Ctrl-C: exit 130, a newer checkpoint, still no output
    m = ckpt.stat().st_mtime
    p = start(args + ["--resume"], tmp_path)
    wait_for(ckpt, newer_than=m)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "resume" in err
    assert not out.exists()
    c2 = load_state(ckpt).collisions
    assert c2 > c1
    # 3. resume to the end: the same kind of final state as an uninterrupted run
    p = start(args + ["--resume", "--quiet"], tmp_path)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    pk = hardpack.read(out)
    assert pk.info["stop_reason"] == "pressure" and pk.info["reduced_pressure"] >= 1e12
    assert pk.info["collisions"] > c2
    assert pk.info["max_overlap"] < 1e-9
    assert 0.62 < pk.phi < 0.66
    assert not ckpt.exists()
    assert not list(tmp_path.glob("*.part"))                     # no half-written output left behind
