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

ROOT = Path(__file__).resolve().parents[2]


def start(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "hardpack", "generate", *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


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
    assert not (tmp_path / "small.h5.ckpt.h5").exists()  # removed after success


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
    assert not list(tmp_path.glob("*.part"))  # no half-written output left behind


# ------------------------------------------------------------ refused before any work
@pytest.fixture
def no_work(monkeypatch):
    """Fail if the generator is reached (the command must refuse before any work)."""
    import hardpack._ls_kernel as K
    import hardpack.generator as G

    def boom(*a, **k):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(G, "generate", boom)
    monkeypatch.setattr(K, "run_window", boom)


def run_main(args, capsys):
    from hardpack.cli import main

    rc = main(["generate", *args])
    return rc, capsys.readouterr().err


def test_unwritable_output_paths_are_refused_before_work(tmp_path, capsys, no_work):
    folder = tmp_path / "out.h5"
    folder.mkdir()  # an existing folder as the output
    rc, err = run_main(["--n", "50", "-o", str(folder)], capsys)
    assert rc == 2 and "--output" in err and str(folder) in err and "is a folder" in err
    afile = tmp_path / "afile"
    afile.write_text("x")  # the checkpoint's folder is a file
    ck = afile / "ck.h5"
    rc, err = run_main(["--n", "50", "-o", str(tmp_path / "p.h5"), "--checkpoint", str(ck)], capsys)
    assert rc == 2 and "--checkpoint" in err and str(ck) in err and "is a file, not a folder" in err
    rc, err = run_main(["--n", "50", "-o", str(tmp_path / "missing" / "p.h5")], capsys)
    assert rc == 2 and "does not exist" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("rate", ["1e200", "1e300", "1e500", "150"])
def test_overflowing_growth_rate_is_refused_at_once(tmp_path, capsys, monkeypatch, rate):
    import hardpack._ls_kernel as K

    def boom(*a, **k):
        raise AssertionError("the kernel was started with an overflowing growth rate")

    monkeypatch.setattr(K, "run_window", boom)
    out = str(tmp_path / "g.h5")
    rc, err = run_main(["--n", "50", "--growth-rate", rate, "-o", out, "-q"], capsys)
    assert rc == 2 and "--growth-rate:" in err and "[0, 100]" in err, err
    rc, err = run_main(["--n", "50", "--final-growth-rate", rate, "-o", out], capsys)
    assert rc == 2 and "--final-growth-rate:" in err and "(0, 100]" in err, err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_promptly_with_a_checkpoint(tmp_path, sig):
    """SIGTERM (SLURM, timeout) and SIGINT end a run within a window (≤ ~2 s), exit 130, leave a checkpoint."""
    ckpt = tmp_path / "s.h5.ckpt.h5"
    p = start(
        ["--n", "2000", "--seed", "1", "--growth-rate", "0.001", "--checkpoint-interval", "1000", "-o", "s.h5"],
        tmp_path,
    )
    t0 = time.time()
    line = p.stderr.readline()  # the first progress line: ~2 s into the run
    while line and not line.startswith("LS:") and time.time() - t0 < 120:
        line = p.stderr.readline()
    assert line.startswith("LS:"), line
    assert not ckpt.exists()  # no periodic checkpoint yet (interval 1000 s)
    t_sig = time.time()
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert time.time() - t_sig < 10, "the run did not stop within a window"
    assert p.returncode == 130, err
    assert f"checkpoint in {ckpt.name}" in err and "--resume" in err
    assert load_state(ckpt).n == 2000


def make_checkpoint(path, n=300, seed=1, growth_rate=0.05):
    """A checkpoint as an interrupted ``generate --n n --seed seed --growth-rate growth_rate`` leaves it."""
    import hardpack.generator as G

    st = G.init(n, seed=seed)
    st.params.update(
        growth_rate=growth_rate, stop_pressure=1e12, target_phi=None, final_growth_rate=growth_rate, final_pressure=1e3
    )
    G.save_state(st, path)


def test_resume_arguments_must_agree_with_the_checkpoint(tmp_path, capsys):
    out = tmp_path / "r.h5"
    ckpt = tmp_path / "r.h5.ckpt.h5"
    make_checkpoint(ckpt)
    rc, err = run_main(["--resume", "--n", "5000", "--seed", "9", "-o", str(out)], capsys)
    assert rc == 2 and "--n: 5000 disagrees" in err and "(--n 300)" in err, err
    rc, err = run_main(["--resume", "--seed", "9", "-o", str(out)], capsys)
    assert rc == 2 and "--seed: 9 disagrees" in err and "(--seed 1)" in err, err
    rc, err = run_main(["--resume", "--growth-rate", "0.02", "-o", str(out)], capsys)
    assert rc == 2 and "--growth-rate: 0.02 disagrees" in err and "0.05" in err, err
    assert not out.exists() and ckpt.exists()
    # not given: taken from the checkpoint (N = 300, seed 1, γ = 0.05 instead of the default 0.02)
    rc, err = run_main(["--resume", "--n", "300", "--max-collisions", "20000", "-q", "-o", str(out)], capsys)
    assert rc == 0, err
    pk = hardpack.read(out)
    assert pk.n == 300 and pk.info["seed"] == 1 and pk.info["growth_rate"] == 0.05
    assert pk.info["collisions"] == 20000 and not ckpt.exists()


def test_existing_checkpoint_is_not_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "f.h5"
    ckpt = tmp_path / "f.h5.ckpt.h5"
    make_checkpoint(ckpt, n=300, seed=4)
    before = ckpt.read_bytes()
    rc, err = run_main(["--n", "200", "-o", str(out)], capsys)
    assert rc == 2 and str(ckpt) in err and "--resume" in err and "--force" in err, err
    assert ckpt.read_bytes() == before and not out.exists()
    rc, err = run_main(["--n", "200", "--resume", "--force", "-o", str(out)], capsys)
    assert rc == 2 and "--force" in err
    # --force starts afresh (N = 200, not the checkpoint's 300); -q is the short --quiet
    rc, err = run_main(["--n", "200", "--max-collisions", "5000", "--force", "-q", "-o", str(out)], capsys)
    assert rc == 0, err
    assert "LS:" not in err and hardpack.read(out).n == 200 and not ckpt.exists()
