"""Checkpoints: atomic writes, exact continuation, and a killed run resumed to the same state."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import relax
from hardpack import read
from relax.checkpoint import fingerprint, read_checkpoint, write_checkpoint

ROOT = Path(__file__).resolve().parents[1]
RCP = ROOT / "scenes" / "rcp-line.toml"
LS = ROOT / "data_small" / "ls_n1000_s1.h5"


def test_write_read_roundtrip_and_no_partial_file(tmp_path):
    path = tmp_path / "c.npz"
    write_checkpoint(path, {"x": np.arange(6.0).reshape(2, 3)}, {"fingerprint": "ab", "steps": 3})
    arrays, header = read_checkpoint(path)
    assert header == {"fingerprint": "ab", "steps": 3}
    assert arrays["x"].tolist() == [[0, 1, 2], [3, 4, 5]]
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]   # no temporary left behind
    with pytest.raises(FileNotFoundError, match="without --resume"):
        read_checkpoint(tmp_path / "none.npz")
    assert fingerprint({"a": 1}, 0.1, 10) != fingerprint({"a": 1}, 0.2, 10)


def _scene(tmp_path):
    text = RCP.read_text().replace('packing = "../data_small/ls_n1000_s1.h5"', f'packing = "{LS}"')
    text = text.replace('checkpoint_interval = "10 s"', 'checkpoint_interval = "0.3 s"')
    p = tmp_path / "rcp.toml"
    p.write_text(text)
    return p


def test_interrupted_run_continues_exactly(tmp_path):
    """Stopping after k steps and resuming from the checkpoint gives the uninterrupted result."""
    sc = _scene(tmp_path)
    ck = tmp_path / "run.ckpt.npz"
    full = relax.run(sc, None, mu=0.5, progress=False)
    part = relax.run(sc, None, mu=0.5, progress=False, checkpoint=ck, max_steps=full.info["steps"] // 2)
    assert not part.info["converged"] and ck.is_file()
    done = relax.run(sc, None, mu=0.5, progress=False, checkpoint=ck, resume=True)
    assert done.info["converged"] and not ck.exists()      # removed once converged
    assert abs(done.info["Z"] - full.info["Z"]) <= 0.05
    assert abs(done.packing_fraction - full.packing_fraction) <= 0.002
    with pytest.raises(ValueError, match="another scene"):
        relax.run(sc, None, mu=0.7, progress=False, checkpoint=part_ck(tmp_path, sc), resume=True)


def part_ck(tmp_path, sc):
    ck = tmp_path / "other.ckpt.npz"
    relax.run(sc, None, mu=0.5, progress=False, checkpoint=ck, max_steps=10)
    return ck


def test_killed_process_resumes_to_same_state(tmp_path):
    """SIGKILL a `python -m relax` run after its first checkpoint; --resume reaches the same Z and φ."""
    sc = _scene(tmp_path)
    out = tmp_path / "out.h5"
    ck = tmp_path / "out.h5.ckpt.npz"
    cmd = [sys.executable, "-m", "relax", str(sc), "--mu", "1", "-o", str(out), "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    t0 = time.time()
    while not ck.exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before its first checkpoint; nothing to kill"
    header0 = read_checkpoint(ck)[1]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not out.exists()                                   # no half-written output
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]
    res = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    resumed = read(out)
    assert resumed.info["steps"] > header0["steps"]
    ref = relax.run(sc, None, mu=1.0, progress=False)
    assert abs(resumed.info["Z"] - ref.info["Z"]) <= 0.05
    assert abs(resumed.packing_fraction - ref.packing_fraction) <= 0.002
