"""``coordinon generate``: the command-line face of :func:`hardpack.generator.generate`.

Examples::

    coordinon generate --n 10000 --seed 1 -o jammed.h5
    coordinon generate --n 5000 --polydispersity 0.1 --growth-rate 1e-3 --stop-pressure 1e12 -o p.h5
    coordinon generate --n 10000 --seed 1 -o jammed.h5 --resume     # after Ctrl-C or kill

Progress (collisions/s, φ, p) goes to stderr every ~2 s, and the stop reason
at the end.  A checkpoint (default ``<output>.ckpt.h5``) is written every
``--checkpoint-interval`` seconds and on Ctrl-C/SIGTERM (exit status 130);
``--resume`` continues from it.  The output is written only through
:meth:`Packing.write` (atomic), and the checkpoint is removed after success.
Exit status 0 on every normal stop (pressure, target φ, budgets), 2 on bad
input.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ``generate`` options to ``p``."""
    from .generator import DEFAULT_GROWTH_RATE

    g = p.add_argument_group("spheres")
    g.add_argument("--n", type=int, help="number of spheres (≥ 2)")
    g.add_argument("--polydispersity", type=float, default=0.0,
                   help="std/mean of log-normal diameters (default 0: monodisperse)")
    g.add_argument("--size-ratio", type=float, default=None,
                   help="binary 50:50 mixture with diameter ratio 1:SIZE_RATIO")
    g.add_argument("--radii-file", default=None,
                   help="text file with one radius per line (only the ratios matter)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--phi-init", type=float, default=0.3,
                   help="starting volume fraction of the random insertion (default 0.3, at most 0.35)")
    r = p.add_argument_group("compression and stopping")
    r.add_argument("--growth-rate", type=float, default=DEFAULT_GROWTH_RATE,
                   help=f"γ = d ln(diameter)/dt in units of sqrt(kT/m)/diameter (default {DEFAULT_GROWTH_RATE})")
    r.add_argument("--final-growth-rate", type=float, default=None,
                   help="growth rate once p > --final-pressure (default: --growth-rate); "
                        "10x slower gives near-isostatic contacts")
    r.add_argument("--final-pressure", type=float, default=1e3,
                   help="reduced pressure where the final approach starts (default 1e3)")
    r.add_argument("--stop-pressure", type=float, default=1e12,
                   help="stop when the reduced pressure PV/(NkT) reaches this (default 1e12)")
    r.add_argument("--target-phi", type=float, default=None, help="stop at this volume fraction")
    r.add_argument("--max-collisions", type=int, default=None, help="collision budget")
    r.add_argument("--max-time", type=float, default=None, help="wall-clock budget, seconds")
    o = p.add_argument_group("output")
    o.add_argument("-o", "--output", required=True, help="output packing (.h5)")
    o.add_argument("--checkpoint", default=None, help="checkpoint path (default: <output>.ckpt.h5)")
    o.add_argument("--checkpoint-interval", type=float, default=5.0,
                   help="seconds between checkpoints (default 5)")
    o.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    o.add_argument("--quiet", action="store_true", help="no progress lines")


def _read_radii(path):
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"--radii-file: {path} does not exist")
    try:
        r = np.loadtxt(path, dtype=np.float64, ndmin=1)
    except ValueError as exc:
        raise ValueError(f"--radii-file: {path} is not one number per line ({exc})") from None
    return r.reshape(-1)


def run(args) -> int:
    """Run ``coordinon generate`` with parsed ``args``; return the exit status."""
    from .generator import STOP_REASONS, generate

    out = Path(args.output)
    if out.suffix.lower() not in (".h5", ".hdf5"):
        raise ValueError(f"--output: {out} must end in .h5 (the coordinon packing format); "
                         "export other formats afterwards with `coordinon export`")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        raise FileNotFoundError(f"--output: folder {out.parent} does not exist; create it first")
    ckpt = Path(args.checkpoint) if args.checkpoint else out.with_name(out.name + ".ckpt.h5")
    radii = _read_radii(args.radii_file) if args.radii_file else None
    n = args.n
    if args.resume and not ckpt.exists():
        raise FileNotFoundError(f"--resume: checkpoint {ckpt} does not exist; run without --resume")
    try:
        packing = generate(n, radii=radii, polydispersity=args.polydispersity, size_ratio=args.size_ratio,
                           seed=args.seed, phi_init=args.phi_init, growth_rate=args.growth_rate,
                           stop_pressure=args.stop_pressure, target_phi=args.target_phi,
                           max_collisions=args.max_collisions, max_time=args.max_time,
                           checkpoint=str(ckpt), checkpoint_interval=args.checkpoint_interval,
                           resume=args.resume, progress=not args.quiet,
                           final_growth_rate=args.final_growth_rate, final_pressure=args.final_pressure)
    except KeyboardInterrupt:
        print(f"coordinon generate: interrupted; checkpoint in {ckpt} (continue with --resume)", file=sys.stderr)
        return 130
    packing.write(out)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(ckpt)
    info = packing.info
    reason = info["stop_reason"]
    print(f"coordinon generate: stopped: {reason} ({STOP_REASONS.get(reason, '')}); N={packing.n} "
          f"phi={packing.packing_fraction:.6f} p={info['reduced_pressure']:.4e} "
          f"collisions={info['collisions']} wall={info['wall_time_s']:.1f}s max_overlap={info['max_overlap']:.2e} "
          f"-> {out}", file=sys.stderr)
    return 0
