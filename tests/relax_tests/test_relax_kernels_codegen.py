"""relax._kernels_codegen: one generated module per effect set, cached by numba across processes.

The compile counts come from numba's ``numba:compile`` event, which fires only when a
function is really compiled (a function loaded from the cache does not fire it).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from relax import _kernels_codegen as G
from relax import _kernels_step as K

ROOT = Path(__file__).resolve().parents[2]

# A small relax run (N = 300, RCP line, μ = 0.1, 400 steps) that prints the functions numba compiled.
CHILD = r"""
import json, sys
from numba.core import event as ev
compiled = []
class Count(ev.Listener):
    def on_start(self, event):
        f = event.data["dispatcher"].py_func
        compiled.append(f"{f.__module__}.{f.__qualname__}")
    def on_end(self, event):
        pass
ev.register("numba:compile", Count())
import relax
r = relax.run(sys.argv[1], sys.argv[2], mu=0.1, progress=False, max_steps=400)
assert r.info["steps"] == 400
print(json.dumps(compiled))
"""


def _compiled(env=None):
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            CHILD,
            str(ROOT / "scenes" / "rcp-line.toml"),
            str(ROOT / "data_small" / "ls_n300_s1.h5"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def _relax_kernels(names):
    return [n for n in names if n.startswith(("relax.", "_coordinon_kernel_"))]


def test_second_process_loads_the_relax_kernels_from_the_cache():
    """Run the same small relax in two processes (this checkout's cache); the second compiles nothing.
    Before the fix the step kernel and pair loops were closures, compiled again by every process."""
    _compiled()  # fills the cache if it is cold (then it compiles, ~20 s)
    second = _compiled()
    assert second == [], f"compiled again in the second process: {second}"


@pytest.mark.slow
def test_fresh_cache_dir_compiles_once(tmp_path):
    """With NUMBA_CACHE_DIR pointed at an empty folder: the first process compiles the step kernel
    and both pair loops, the second none (the generated sources also live in that folder)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    first = _relax_kernels(_compiled(env))
    assert {
        "_coordinon_kernel_step_f1r0k0d2b0l1s1g0i0p0.chunk",
        "_coordinon_kernel_pairs_f1r0k0d2c0.pair_forces",
        "_coordinon_kernel_pairs_f1r0k0d2c1.pair_forces",
    } <= set(first)
    assert _compiled(env) == []
    assert sorted(p.name for p in (tmp_path / "coordinon_kernels").glob("*.py")) == [
        "pairs_f1r0k0d2c0.py",
        "pairs_f1r0k0d2c1.py",
        "step_f1r0k0d2b0l1s1g0i0p0.py",
    ]


def test_generated_text_is_the_template_with_its_flags():
    flags = {"FRIC": True, "ROLL": False, "RSPR": False, "DMODE": 3, "REC": True}
    text = G.module_text("pairs", flags)
    template = (ROOT / "relax" / "_tpl_pairs.py").read_text()
    block = "FRIC = True\nROLL = False\nRSPR = False\nDMODE = 3\nREC = True\n"
    assert block in text and f"# sources {G._sources_hash()}" in text
    # everything but the stamp and the flag block is the template, line for line
    body = text.split(G._END + "\n", 1)[1]
    assert template.split(G._END + "\n", 1)[1] == body
    mod = G.kernel_module("pairs", fric=True, roll=False, rspr=False, dmode=3, rec=True)
    assert (mod.FRIC, mod.ROLL, mod.DMODE, mod.REC, mod.ROT) == (True, False, 3, True, True)
    assert G.kernel_module("pairs", fric=True, roll=False, rspr=False, dmode=3, rec=True) is mod
    with pytest.raises(TypeError, match="flags must be exactly"):
        G.kernel_module("pairs", fric=True)


def test_a_changed_source_rewrites_the_generated_module(tmp_path, monkeypatch):
    """numba checks only the time stamp of the file that defines a function, so the hash of every
    source the kernels depend on is part of the generated text: a change rewrites the file."""
    monkeypatch.setattr(G, "_DIR", tmp_path)
    flags = {"FRIC": False, "ROLL": False, "RSPR": False, "DMODE": 0, "REC": False}
    path = tmp_path / "pairs_test.py"
    G._write_if_changed(path, G.module_text("pairs", flags))
    stamp = path.stat().st_mtime_ns
    G._write_if_changed(path, G.module_text("pairs", flags))
    assert path.stat().st_mtime_ns == stamp  # same text: not touched (numba's cache stays valid)
    monkeypatch.setattr(G, "_HASH", "0" * 20)  # as if a template or dependency had changed
    G._write_if_changed(path, G.module_text("pairs", flags))
    assert "# sources " + "0" * 20 in path.read_text()


def test_make_chunk_returns_the_generated_kernel():
    chunk = K.make_chunk(True, False, False, 2, False, True, True, False)
    mod = sys.modules["_coordinon_kernel_step_f1r0k0d2b0l1s1g0i0p0"]
    assert chunk is mod.chunk and (mod.FRIC, mod.LOCAL, mod.SERVO, mod.BG, mod.GRAV) == (True, True, True, False, False)
