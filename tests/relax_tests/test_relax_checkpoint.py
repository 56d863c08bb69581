"""Checkpoints: the shared layout (hardpack.checkpoint: envelope, round trip, refusals of another format,
version or stage, atomic writes), bit-for-bit continuation (after max_steps, SIGINT, SIGTERM, SIGKILL),
refusals (missing, corrupt, older .npz, or made from another input)."""

import math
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
from relax.driver import CHUNK_STEPS, RunInterrupted

ROOT = Path(__file__).resolve().parents[2]
RCP = ROOT / "scenes" / "rcp-line.toml"
LS = ROOT / "data_small" / "ls_n1000_s1.h5"
LS300 = ROOT / "data_small" / "ls_n300_s1.h5"
POLY = ROOT / "data_small" / "ls_n1000_poly0.1_s3.h5"


def _scene300(tmp_path, fraction=0.5):
    """The RCP-line scene on the N = 300 LS packing, a checkpoint at every chunk boundary after 10 ms."""
    text = RCP.read_text().replace('packing = "../data_small/ls_n1000_s1.h5"', f'packing = "{LS300}"')
    text = text.replace('checkpoint_interval = "10 s"', 'checkpoint_interval = "0.01 s"')
    text = text.replace("fraction = 0.5", f"fraction = {fraction}")
    p = tmp_path / "rcp300.toml"
    p.write_text(text)
    return p


def assert_same_bits(a, b):
    """Two relax outputs are bit-identical: positions, velocities, box, contact table, residuals, steps."""
    assert a.info["steps"] == b.info["steps"]
    for name in ("positions", "velocities", "box", "radii"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for key in ("i", "j", "shift", "overlap", "fn", "ft", "sliding"):
        assert np.array_equal(a.contacts[key], b.contacts[key]), key
    for key in ("force_residual", "torque_residual", "rattler"):
        assert np.array_equal(a.particle_data[key], b.particle_data[key]), key
    for key in ("Z", "phi", "pressure", "max_unbalanced_force_ratio", "ke_per_grain", "converged"):
        assert a.info[key] == b.info[key], key


def force_balance_ratio(p):
    """max_i |Σ_c F_c| / ⟨|f_n|⟩ from the output's contact table alone (numpy, not the engine's residual)."""
    f = p.contacts["fn"] + p.contacts["ft"]  # force on j from i, N
    net = np.zeros((p.n, 3))
    np.add.at(net, p.contacts["j"], f)
    np.add.at(net, p.contacts["i"], -f)
    return float(np.sqrt((net**2).sum(axis=1)).max() / np.linalg.norm(p.contacts["fn"], axis=1).mean())


def test_write_read_roundtrip_and_no_partial_file(tmp_path):
    path = tmp_path / "c.ckpt.h5"
    write_checkpoint(path, {"x": np.arange(6.0).reshape(2, 3)}, {"fingerprint": "ab", "steps": 3})
    arrays, header = read_checkpoint(path)
    assert header == {"fingerprint": "ab", "steps": 3}
    assert arrays["x"].tolist() == [[0, 1, 2], [3, 4, 5]]
    assert [p.name for p in tmp_path.iterdir()] == ["c.ckpt.h5"]  # no temporary left behind
    with pytest.raises(FileNotFoundError, match="without --resume"):
        read_checkpoint(tmp_path / "none.ckpt.h5")
    assert fingerprint({"a": 1}, 0.1, 10) != fingerprint({"a": 1}, 0.2, 10)


def test_shared_layout_envelope_and_bit_exact_round_trip(tmp_path):
    """hardpack.checkpoint: the documented envelope (format, format_version, stage, json) and the
    arrays under /state, read back with their dtype, shape and bits (empty arrays and NaN included)."""
    import h5py

    from hardpack import checkpoint as ck

    rng = np.random.default_rng(0)
    arrays = {
        "x": rng.random((7, 3)),
        "w": np.zeros((0, 3)),
        "nbs": np.arange(6, dtype=np.int32).reshape(2, 3),
        "start": np.arange(8, dtype=np.int64),
        "flag": np.array([True, False]),
        "prm": np.array([np.nan, np.inf, -0.0, 5e-324]),
    }
    header = {"steps": 400, "pre_phi": float("nan"), "scene": Path("/a/b.toml"), "compression": {"stage": "hold"}}
    path = tmp_path / "s.ckpt.h5"
    ck.write_checkpoint(path, "relax", arrays, header)
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == ck.CHECKPOINT_FORMAT == "coordinon.checkpoint"
        assert f.attrs["format_version"] == ck.CHECKPOINT_VERSION == 1
        assert f.attrs["stage"] == "relax" and "coordinon_version" in f.attrs and "created" in f.attrs
        assert sorted(f["state"]) == sorted(arrays)
    got, head = ck.read_checkpoint(path, "relax")
    assert head["steps"] == 400 and math.isnan(head["pre_phi"]) and head["scene"] == "/a/b.toml"
    assert head["compression"] == {"stage": "hold"}
    for name, a in arrays.items():
        assert got[name].dtype == a.dtype and got[name].shape == a.shape, name
        assert got[name].tobytes() == a.tobytes(), name
    with pytest.raises(ValueError, match="stage"):
        ck.write_checkpoint(path, "sweep", arrays, header)


def test_checkpoint_wall_s_reads_the_header_only_and_is_zero_without_a_checkpoint(tmp_path):
    """The ETA's peek at a checkpoint: its header's wall_time_s for either stage; 0.0 for no
    file, a file that is not HDF5, a packing file, or a header without a usable time."""
    from hardpack import checkpoint as ck

    path = tmp_path / "w.ckpt.h5"
    for stage, wall in (("relax", 1234.5), ("ls", 7.25)):
        ck.write_checkpoint(path, stage, {"x": np.zeros(3)}, {"wall_time_s": wall, "steps": 9})
        assert ck.checkpoint_wall_s(path) == wall
    for header in ({}, {"wall_time_s": "soon"}, {"wall_time_s": float("nan")}, {"wall_time_s": -3.0}):
        ck.write_checkpoint(path, "relax", {"x": np.zeros(3)}, header)
        assert ck.checkpoint_wall_s(path) == 0.0, header
    assert ck.checkpoint_wall_s(tmp_path / "none.ckpt.h5") == 0.0
    junk = tmp_path / "junk.ckpt.h5"
    junk.write_bytes(b"not a checkpoint")
    assert ck.checkpoint_wall_s(junk) == 0.0
    packing = tmp_path / "packing.h5"
    read(LS300).write(packing)
    assert ck.checkpoint_wall_s(packing) == 0.0
    assert ck.checkpoint_header(packing) is None and ck.checkpoint_header(junk) is None


def _rewrite_attr(path, name, value):
    import h5py

    with h5py.File(path, "r+") as f:
        f.attrs[name] = value


def test_another_version_stage_or_format_is_refused_naming_the_file_and_fix(tmp_path):
    from hardpack import checkpoint as ck

    path = tmp_path / "v.ckpt.h5"
    ck.write_checkpoint(path, "relax", {"x": np.zeros(3)}, {})
    _rewrite_attr(path, "format_version", 2)
    with pytest.raises(
        ck.CheckpointError,
        match=rf"^{path}: a checkpoint of format_version 2; this coordinon "
        r"reads version 1 only; delete it and run without --resume",
    ):
        read_checkpoint(path)
    ck.write_checkpoint(path, "ls", {"x": np.zeros(3)}, {})
    with pytest.raises(
        ck.CheckpointError,
        match=rf"^{path}: a checkpoint of the LS stage \(stage 'ls'\), "
        r"not of the relax stage; give this run's own checkpoint",
    ):
        read_checkpoint(path)
    # a packing file given as the checkpoint: refused, and the message does not say to delete it
    packing = tmp_path / "packing.h5"
    read(LS300).write(packing)
    with pytest.raises(ck.CheckpointError, match=r"not a relax checkpoint \(format 'coordinon.packing'") as info:
        read_checkpoint(packing)
    assert "delete" not in str(info.value) and packing.is_file()
    # the numpy .npz checkpoints of earlier coordinon versions: said so, not "corrupt"
    old = tmp_path / "out.h5.ckpt.npz"
    np.savez(old, x=np.zeros(3), _header=np.frombuffer(b"{}", dtype=np.uint8))
    with pytest.raises(
        ValueError,
        match=rf"^{old}: a numpy .npz checkpoint, written by a coordinon older "
        r"than .*cannot be resumed: delete it and run without --resume",
    ):
        read_checkpoint(old)


def test_checkpoint_write_is_atomic(tmp_path):
    """A write that fails half-way (an array h5py cannot store) leaves the earlier checkpoint as it
    was and no temporary file beside it."""
    path = tmp_path / "a.ckpt.h5"
    write_checkpoint(path, {"x": np.ones(4)}, {"steps": 200})
    before = path.read_bytes()
    with pytest.raises(TypeError):
        write_checkpoint(path, {"x": np.zeros(4), "bad": np.array([object()], dtype=object)}, {"steps": 400})
    assert path.read_bytes() == before and read_checkpoint(path)[1] == {"steps": 200}
    assert [p.name for p in tmp_path.iterdir()] == ["a.ckpt.h5"]


def _scene(tmp_path):
    text = RCP.read_text().replace('packing = "../data_small/ls_n1000_s1.h5"', f'packing = "{LS}"')
    text = text.replace('checkpoint_interval = "10 s"', 'checkpoint_interval = "0.3 s"')
    p = tmp_path / "rcp.toml"
    p.write_text(text)
    return p


def test_interrupted_run_continues_bit_for_bit(tmp_path):
    """Stopping on the chunk grid and resuming from the checkpoint gives the uninterrupted run's bits,
    and the result is in force balance by an independent count (before the fix a resumed run was
    declared converged at once, with zero forces)."""
    sc = _scene300(tmp_path)
    ck = tmp_path / "run.ckpt.h5"
    full = relax.run(sc, None, mu=0.1, progress=False)
    assert full.info["converged"]
    k = (full.info["steps"] // 2) // CHUNK_STEPS * CHUNK_STEPS
    part = relax.run(sc, None, mu=0.1, progress=False, checkpoint=ck, max_steps=k)
    assert not part.info["converged"] and part.info["steps"] == k and ck.is_file()
    # the header says where the run is, for a sweep's progress lines (read without the arrays)
    from hardpack.checkpoint import checkpoint_header

    head = checkpoint_header(ck)
    assert head["stage"] == "relax" and head["steps"] == k and head["phi"] == part.info["phi"]
    assert head["pressure_pa"] == pytest.approx(part.info["pressure"], rel=1e-9)  # Σ F_n r / 3V = tr σ / 3
    done = relax.run(sc, None, mu=0.1, progress=False, checkpoint=ck, resume=True)
    assert done.info["converged"] and not ck.exists()  # removed once converged
    assert_same_bits(done, full)
    tol = float(relax.Scene.from_toml(sc).params["stop.force_tol"])
    assert force_balance_ratio(done) < tol
    with pytest.raises(ValueError, match="another scene"):
        relax.run(sc, None, mu=0.7, progress=False, checkpoint=part_ck(tmp_path, sc), resume=True)


def test_resume_refuses_another_input(tmp_path):
    """A checkpoint made from one packing is not continued with another of the same N."""
    sc = _scene(tmp_path)
    ck = tmp_path / "mono.ckpt.h5"
    relax.run(sc, None, mu=0.1, progress=False, checkpoint=ck, max_steps=CHUNK_STEPS)
    with pytest.raises(ValueError, match="another input packing"):
        relax.run(sc, POLY, mu=0.1, progress=False, checkpoint=ck, resume=True)


def test_resume_refuses_missing_and_corrupt_checkpoints(tmp_path):
    sc = _scene300(tmp_path)
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        relax.run(sc, None, mu=0.1, progress=False, checkpoint=tmp_path / "none.ckpt.h5", resume=True)
    ck = tmp_path / "c.ckpt.h5"
    relax.run(sc, None, mu=0.1, progress=False, checkpoint=ck, max_steps=CHUNK_STEPS)
    data = ck.read_bytes()
    for name, blob in (("truncated", data[: len(data) // 2]), ("garbage", b"\x00" * 100), ("empty", b"")):
        bad = tmp_path / f"{name}.ckpt.h5"
        bad.write_bytes(blob)
        with pytest.raises(ValueError, match=f"{bad}: not a readable relax checkpoint.*delete it"):
            relax.run(sc, None, mu=0.1, progress=False, checkpoint=bad, resume=True)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "relax",
            str(sc),
            "--mu",
            "0.1",
            "-o",
            str(tmp_path / "t.h5"),
            "--checkpoint",
            str(tmp_path / "truncated.ckpt.h5"),
            "--resume",
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert r.returncode == 2 and "truncated.ckpt.h5: not a readable relax checkpoint" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


_REF: dict = {}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_then_resume_is_bit_for_bit(tmp_path, sig, sigint_handled):
    """SIGINT or SIGTERM a `python -m relax` run: it checkpoints at the next chunk boundary, says
    --resume and exits 130 / 143; --resume then gives the uninterrupted run's bits, in force balance."""
    sc = _scene300(tmp_path, fraction=0.2)  # ~2·10^4 steps, ~0.7 s: time to interrupt it
    out = tmp_path / "out.h5"
    ck = tmp_path / "out.h5.ckpt.h5"
    # SIGINT through `python -m relax`, SIGTERM through `coordinon relax`: both entry points
    exe = (
        [sys.executable, "-m", "relax"]
        if sig == signal.SIGINT
        else [str(Path(sys.executable).parent / "coordinon"), "relax"]
    )
    cmd = exe + [str(sc), "--mu", "0.1", "-o", str(out), "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not ck.exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.005)
    assert proc.poll() is None, "the run finished before its first checkpoint; nothing to interrupt"
    proc.send_signal(sig)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 128 + sig, err
    assert "continue with --resume" in err and signal.Signals(sig).name in err
    assert not out.exists()
    steps = read_checkpoint(ck)[1]["steps"]
    assert steps % CHUNK_STEPS == 0 and steps > 0
    res = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    resumed = read(out)
    assert resumed.info["converged"] and resumed.info["steps"] > steps
    if "signal" not in _REF:  # the uninterrupted run, shared by both signals
        _REF["signal"] = relax.run(sc, None, mu=0.1, progress=False)
    ref = _REF["signal"]
    assert_same_bits(resumed, ref)
    assert force_balance_ratio(resumed) < float(relax.Scene.from_toml(sc).params["stop.force_tol"])


def test_interrupt_in_process_raises_run_interrupted(tmp_path, monkeypatch, sigint_handled):
    """A SIGINT arriving mid-run is held to the next chunk boundary, then checkpointed and raised."""
    sc = _scene300(tmp_path)
    ck = tmp_path / "i.ckpt.h5"
    from relax.engine import Engine

    real = Engine.step
    calls = []

    def step(self, n, record=False):
        calls.append(n)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)  # delivered while the chunk is being stepped
        return real(self, n, record)

    monkeypatch.setattr(Engine, "step", step)
    with pytest.raises(RunInterrupted) as info:
        relax.run(sc, None, mu=0.1, progress=False, checkpoint=ck)
    assert info.value.signum == signal.SIGINT and info.value.checkpoint == str(ck)
    header = read_checkpoint(ck)[1]
    assert header["steps"] == info.value.steps and header["steps"] % CHUNK_STEPS == 0


def part_ck(tmp_path, sc):
    ck = tmp_path / "other.ckpt.h5"
    relax.run(sc, None, mu=0.5, progress=False, checkpoint=ck, max_steps=10)
    return ck


def test_killed_process_resumes_to_same_state(tmp_path):
    """SIGKILL a `python -m relax` run after its first checkpoint; --resume reaches the same Z and φ."""
    sc = _scene(tmp_path)
    out = tmp_path / "out.h5"
    ck = tmp_path / "out.h5.ckpt.h5"
    cmd = [sys.executable, "-m", "relax", str(sc), "--mu", "1", "-o", str(out), "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    t0 = time.time()
    while not ck.exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before its first checkpoint; nothing to kill"
    header0 = read_checkpoint(ck)[1]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not out.exists()  # no half-written output
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]
    res = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    resumed = read(out)
    assert resumed.info["steps"] > header0["steps"]
    ref = relax.run(sc, None, mu=1.0, progress=False)
    assert_same_bits(resumed, ref)  # checkpoints lie on the chunk grid, so even SIGKILL resumes exactly
