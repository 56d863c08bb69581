"""Digests of LS and relax outputs for a fixed set of inputs: the check that a refactor is bit-identical.

Not a speed benchmark: it prints one SHA-256 digest per case (positions, radii, box, every
``particle_data`` and ``contacts`` column, the step or collision counts) and writes them as JSON.
A refactor keeps every digest; compare a revision against a stored file with ``--compare``::

    python benchmarks/bit_identity.py -o /tmp/before.json           # on the old revision
    python benchmarks/bit_identity.py --compare /tmp/before.json    # on the new one: rc 1 if any differs

The cases cover the LS generator (monodisperse and polydisperse, the cell and the image-scan
modes, a checkpoint resume, the command of ``data_small/ls_n300_s1.h5``, which must reproduce that
file's bits) and every relax kernel variant (frictionless, friction, rolling resistance,
background damping, walls with gravity, the RLP servo from a random start, 1 and 2 threads).
About 2-3 min on the 2-core machine, numba compilation included.

Stored references in ``benchmarks/results/``: ``bit_identity_5efc172.json`` (before issue 14's
restructuring) and ``bit_identity_5c9ffee.json`` (after the three N = 1000/2000 data_small files
were re-made, 2026-12-17: the five relax cases that read them changed input, the other twelve
digests equal 5efc172's).  Compare kernel changes against the newest.  The rolling columns of
the contact table (``rolling_torque``, ``rolling_full``, 2026-12-17) are newer than 5c9ffee: compare
with it using ``--without rolling_torque,rolling_full`` (17 of 17 identical when they were added).
``bit_identity_ee526fb.json`` is the reference with them (the rolling case's digest is the only
one that differs from 5c9ffee's).  Two cases with gravity walls and rolling resistance came after it
(``relax_settle_rolling*``; the constant-torque one gives the bits of ebdc013, before the wall
spring and the wall columns); with them the newest reference is ``bit_identity_f718090.json``:
compare kernel changes against it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
DATA = ROOT / "data_small"


def digest(packing, extra=(), without=()) -> str:
    """SHA-256 over the packing's arrays (sorted by name, leaving out the columns ``without``) and ``extra`` values."""
    h = hashlib.sha256()
    for arr in (packing.positions, packing.radii, packing.box):
        h.update(np.ascontiguousarray(arr).tobytes())
    for group in (packing.particle_data, packing.contacts or {}):
        for k in sorted(set(group) - set(without)):
            h.update(k.encode())
            h.update(np.ascontiguousarray(group[k]).tobytes())
    for v in extra:
        h.update(repr(v).encode())
    return h.hexdigest()


def _scene_with(base: str, extra_toml: str, tmp: Path) -> Path:
    path = tmp / f"{base}-{abs(hash(extra_toml)) % 10**8}.toml"
    path.write_text((SCENES / f"{base}.toml").read_text() + "\n" + extra_toml)
    return path


def cases(tmp: Path):
    """name -> zero-argument callable returning (packing, extra values)."""
    import hardpack
    import relax

    def ls(**kw):
        def f():
            p = hardpack.generate(progress=False, **kw)
            return p, (p.info.get("collisions"), p.info.get("reduced_pressure"))

        return f

    def ls_resume():
        ck = tmp / "ls.ck.h5"
        kw = dict(n=400, seed=5, growth_rate=0.05, stop_pressure=1e9, progress=False)
        try:
            hardpack.generate(max_collisions=200_000, checkpoint=ck, checkpoint_interval=0.0, **kw)
        except Exception:  # noqa: BLE001 - a stop at max_collisions may return or raise, either is fine here
            pass
        p = hardpack.generate(checkpoint=ck, resume=ck.exists(), **kw)
        return p, (p.info.get("collisions"),)

    def rx(scene, packing=None, **kw):
        def f():
            p = relax.run(scene, packing, progress=False, **kw)
            return p, (p.info.get("steps"), p.info.get("converged"))

        return f

    rolling = _scene_with("rcp-line", "[effects.rolling]\nmu_r = 0.01\n", tmp)
    bg = _scene_with(
        "rcp-line", '[effects.background_damping]\ntranslational = "1e3 1/s"\nrotational = "1e3 1/s"\n', tmp
    )
    # gravity walls with rolling resistance: the wall's constant torque and its rolling spring (2026-12-17)
    settle_roll = _scene_with("settle", "[effects.rolling]\nmu_r = 0.05\n", tmp)
    settle_spring = _scene_with("settle", '[effects.rolling]\nmu_r = 0.05\nmodel = "spring"\n', tmp)
    n300 = DATA / "ls_n300_s1.h5"
    tsuji = tmp / "rcp-tsuji.toml"
    tsuji.write_text((SCENES / "rcp-line.toml").read_text().replace('damping = "restitution"', 'damping = "tsuji"', 1))
    return {
        "ls_n300_s1_command": ls(n=300, seed=1, growth_rate=0.02, stop_pressure=1e12),
        "ls_n1000_poly0.1_s3_p1e8": ls(n=1000, seed=3, polydispersity=0.1, growth_rate=0.05, stop_pressure=1e8),
        "ls_n1000_s1_final_rate": ls(n=1000, seed=1, growth_rate=0.05, final_growth_rate=0.01, stop_pressure=1e10),
        "ls_n40_s2_image_scan": ls(n=40, seed=2, growth_rate=0.05, stop_pressure=1e10),
        "ls_n400_s5_resume": ls_resume,
        "relax_rcp_mu0_n300": rx(SCENES / "rcp-line.toml", n300, mu=0.0),
        "relax_rcp_mu0.1_n300": rx(SCENES / "rcp-line.toml", n300, mu=0.1),
        "relax_rcp_mu1e6_n1000": rx(SCENES / "rcp-line.toml", DATA / "ls_n1000_s1.h5", mu=1e6, max_steps=4000),
        "relax_rcp_rolling_n300": rx(rolling, n300, mu=0.5, max_steps=4000),
        "relax_rcp_background_n300": rx(bg, n300, mu=0.5, max_steps=4000),
        "relax_settle_mu0.5": rx(SCENES / "settle.toml", mu=0.5, max_steps=6000),
        "relax_settle_rolling_mu0.5": rx(settle_roll, mu=0.5, max_steps=150_000),
        "relax_settle_rolling_spring_mu0.5": rx(settle_spring, mu=0.5, max_steps=150_000),
        "relax_rlp_mu1_random_n300": rx(SCENES / "rlp-line.toml", None, mu=1.0, max_steps=6000),
        "relax_rcp_mu0.3_n2000_threads1": rx(
            SCENES / "rcp-line.toml", DATA / "ls_n2000_s2.h5", mu=0.3, max_steps=2000, threads=1
        ),
        "relax_rcp_mu0.3_n2000_threads2": rx(
            SCENES / "rcp-line.toml", DATA / "ls_n2000_s2.h5", mu=0.3, max_steps=2000, threads=2
        ),
        "relax_rcp_tsuji_mu0.3_n2000_threads1": rx(tsuji, DATA / "ls_n2000_s2.h5", mu=0.3, max_steps=2000, threads=1),
        "relax_rcp_tsuji_mu0.3_n2000_threads2": rx(tsuji, DATA / "ls_n2000_s2.h5", mu=0.3, max_steps=2000, threads=2),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, help="write the digests to this JSON file")
    ap.add_argument("--compare", type=Path, help="compare with a JSON file written by -o; rc 1 on any difference")
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument(
        "--without",
        default="",
        help="comma-separated particle/contact columns left out of the digests: compares a revision "
        "that adds output columns (e.g. rolling_torque,rolling_full) with one before them",
    )
    args = ap.parse_args(argv)
    import hardpack

    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        table = cases(tmp)
        names = args.only.split(",") if args.only else list(table)
        out = {}
        for name in names:
            packing, extra = table[name]()
            out[name] = digest(packing, extra, [c for c in args.without.split(",") if c])
            print(f"{name:36s} {out[name][:16]}", flush=True)
            if name == "ls_n300_s1_command":
                # the shipped file must be what its command makes
                ref = hardpack.read(DATA / "ls_n300_s1.h5")
                ok = bool(
                    np.array_equal(packing.positions, ref.positions)
                    and np.array_equal(packing.radii, ref.radii)
                    and np.array_equal(packing.box, ref.box)
                )
                out["data_small/ls_n300_s1.h5 reproduced"] = ok
                print(f"{'data_small/ls_n300_s1.h5 reproduced':36s} {ok}", flush=True)
    if args.output:
        args.output.write_text(json.dumps(out, indent=1) + "\n")
    if args.compare:
        ref = json.loads(args.compare.read_text())
        bad = [k for k in out if k in ref and ref[k] != out[k]]
        missing = [k for k in out if k not in ref]
        for k in bad:
            print(f"DIFFERS: {k}")
        print(
            f"{len(out) - len(bad) - len(missing)} identical, {len(bad)} differ, {len(missing)} not in {args.compare}"
        )
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
