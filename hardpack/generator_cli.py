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

Before any work: the output and checkpoint paths must be writable files (not
folders, in existing writable folders); an existing checkpoint is refused
without ``--resume`` (or ``--force``, which starts afresh and overwrites it);
with ``--resume`` the start and run arguments (``--n``, ``--seed``,
``--polydispersity``, ``--size-ratio``, ``--phi-init``, ``--radii-file``, the
growth rates and pressures, ``--target-phi``) must agree with the checkpoint
where they are given and are taken from it where they are not; only the
budgets and output options may change.
Exit status 0 on every normal stop (pressure, target φ, budgets), 2 on bad
input, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the ``generate`` options to ``p``."""
    from .generator import DEFAULT_GROWTH_RATE, MAX_GROWTH_RATE

    g = p.add_argument_group("spheres")
    g.add_argument("--n", type=int, help="number of spheres (≥ 2)")
    g.add_argument(
        "--polydispersity", type=float, default=None, help="std/mean of log-normal diameters (default 0: monodisperse)"
    )
    g.add_argument(
        "--size-ratio", type=float, default=None, help="binary 50:50 mixture with diameter ratio 1:SIZE_RATIO"
    )
    g.add_argument("--radii-file", default=None, help="text file with one radius per line (only the ratios matter)")
    g.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    g.add_argument(
        "--phi-init",
        type=float,
        default=None,
        help="starting volume fraction of the random insertion (default 0.3, at most 0.35)",
    )
    r = p.add_argument_group("compression and stopping")
    r.add_argument(
        "--growth-rate",
        type=float,
        default=None,
        help=f"γ = d ln(diameter)/dt in units of sqrt(kT/m)/diameter, 0 … {MAX_GROWTH_RATE:g} "
        f"(default {DEFAULT_GROWTH_RATE})",
    )
    r.add_argument(
        "--final-growth-rate",
        type=float,
        default=None,
        help="growth rate once p > --final-pressure (default: --growth-rate); 10x slower gives near-isostatic contacts",
    )
    r.add_argument(
        "--final-pressure",
        type=float,
        default=None,
        help="reduced pressure where the final approach starts (default 1e3)",
    )
    r.add_argument(
        "--stop-pressure",
        type=float,
        default=None,
        help="stop when the reduced pressure PV/(NkT) reaches this (default 1e12)",
    )
    r.add_argument("--target-phi", type=float, default=None, help="stop at this volume fraction")
    r.add_argument("--max-collisions", type=int, default=None, help="collision budget")
    r.add_argument("--max-time", type=float, default=None, help="wall-clock budget, seconds")
    o = p.add_argument_group("output")
    o.add_argument("-o", "--output", required=True, help="output packing (.h5)")
    o.add_argument("--checkpoint", default=None, help="checkpoint path (default: <output>.ckpt.h5)")
    o.add_argument("--checkpoint-interval", type=float, default=5.0, help="seconds between checkpoints (default 5)")
    o.add_argument(
        "--resume",
        action="store_true",
        help="continue from the checkpoint (start and run arguments are taken from it; given ones must agree)",
    )
    o.add_argument(
        "--force", action="store_true", help="start afresh even if the checkpoint exists (it is overwritten)"
    )
    o.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def _read_radii(path):
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"--radii-file: {path} does not exist")
    try:
        r = np.loadtxt(path, dtype=np.float64, ndmin=1)
    except ValueError as exc:
        raise ValueError(f"--radii-file: {path} is not one number per line ({exc})") from None
    return r.reshape(-1)


#: Arguments that define the run: (argparse dest, flag, checkpoint params key; None: N of the state).
_RUN_ARGUMENTS = (
    ("n", "--n", None),
    ("seed", "--seed", "seed"),
    ("polydispersity", "--polydispersity", "polydispersity"),
    ("size_ratio", "--size-ratio", "size_ratio"),
    ("phi_init", "--phi-init", "phi_init"),
    ("growth_rate", "--growth-rate", "growth_rate"),
    ("final_growth_rate", "--final-growth-rate", "final_growth_rate"),
    ("final_pressure", "--final-pressure", "final_pressure"),
    ("stop_pressure", "--stop-pressure", "stop_pressure"),
    ("target_phi", "--target-phi", "target_phi"),
)
_MISSING = object()


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)


def _run_arguments(args, ckpt: Path, radii) -> dict:
    """The run's arguments: defaults for a fresh run; with ``--resume`` the checkpoint's.

    With ``--resume`` every argument that defines the run (the start and the
    compression and stopping parameters) is taken from the checkpoint when it
    is not given, and must agree with it when it is.

    Raises
    ------
    ValueError
        Naming the option, the value given and the checkpoint's value.
    """
    from .generator import DEFAULT_GROWTH_RATE

    defaults = dict(
        seed=0,
        polydispersity=0.0,
        phi_init=0.3,
        growth_rate=DEFAULT_GROWTH_RATE,
        final_pressure=1e3,
        stop_pressure=1e12,
    )
    values = {}
    for dest, _, _ in _RUN_ARGUMENTS:
        given = getattr(args, dest)
        values[dest] = given if given is not None else defaults.get(dest)
    if not args.resume:
        return values
    from ._ls_state import load_state

    state = load_state(ckpt)
    recorded = dict(state.params)
    recorded_n = state.n
    hint = (
        "a resumed run continues the interrupted one unchanged: drop the option (the checkpoint's value "
        "is used), or start afresh with --force (overwrites the checkpoint)"
    )
    for dest, flag, key in _RUN_ARGUMENTS:
        have = recorded_n if key is None else recorded.get(key, _MISSING)
        if have is _MISSING:
            continue  # an older checkpoint without this entry: the given value or default holds
        given = getattr(args, dest)
        if given is None:
            values[dest] = have
        elif not _same(given, have):
            shown = f"{flag} {have!r}" if have is not None else f"no {flag}"
            raise ValueError(f"{flag}: {given!r} disagrees with the checkpoint {ckpt} ({shown}); {hint}")
    if radii is not None:
        rel = radii / radii.mean()
        if rel.shape != state.diameters.shape or not all(map(_same, rel, state.diameters)):
            raise ValueError(
                f"--radii-file: {args.radii_file} does not hold the radii of the checkpoint {ckpt} "
                f"({recorded_n} spheres); {hint}"
            )
    return values


#: Parameters of :func:`hardpack.generator.generate` whose errors are reported under their flag.
_FLAGS = {
    "n": "--n",
    "radii": "--radii-file",
    "seed": "--seed",
    "polydispersity": "--polydispersity",
    "size_ratio": "--size-ratio",
    "phi_init": "--phi-init",
    "growth_rate": "--growth-rate",
    "final_growth_rate": "--final-growth-rate",
    "final_pressure": "--final-pressure",
    "stop_pressure": "--stop-pressure",
    "target_phi": "--target-phi",
    "max_collisions": "--max-collisions",
    "max_time": "--max-time",
    "checkpoint_interval": "--checkpoint-interval",
}


def _as_option_error(exc):
    """The generator's ``"name: message"`` error with ``name`` replaced by its command-line flag."""
    name, sep, rest = str(exc).partition(":")
    if sep and name in _FLAGS:
        return type(exc)(f"{_FLAGS[name]}:{rest}")
    return exc


def run(args) -> int:
    """Run ``coordinon generate`` with parsed ``args``; return the exit status."""
    from .atomic import check_writable
    from .generator import STOP_REASONS, generate

    out = Path(args.output)
    if out.suffix.lower() not in (".h5", ".hdf5"):
        raise ValueError(
            f"--output: {out} must end in .h5 (the coordinon packing format); "
            "export other formats afterwards with `coordinon export`"
        )
    ckpt = Path(args.checkpoint) if args.checkpoint else out.with_name(out.name + ".ckpt.h5")
    # every output path is checked before any work: a run must not end in an unwritable path
    check_writable(out, "--output")
    check_writable(ckpt, "--checkpoint")
    if ckpt.resolve() == out.resolve():
        raise ValueError(f"--checkpoint: {ckpt} is the output file; give another path (default <output>.ckpt.h5)")
    if args.resume and args.force:
        raise ValueError("--force: starts afresh and overwrites the checkpoint, --resume continues it; give one")
    if args.resume and not ckpt.exists():
        raise FileNotFoundError(f"--resume: checkpoint {ckpt} does not exist; run without --resume")
    if not args.resume and ckpt.exists() and not args.force:
        raise FileExistsError(
            f"--checkpoint: {ckpt} exists (left by an interrupted run); continue that run with "
            "--resume, or start afresh with --force (overwrites it) or after deleting it"
        )
    radii = _read_radii(args.radii_file) if args.radii_file else None
    v = _run_arguments(args, ckpt, radii)
    # with --force an old checkpoint stays until this run writes its first one
    old_ckpt = ckpt.stat().st_mtime_ns if ckpt.exists() else None
    try:
        packing = generate(
            v["n"],
            radii=radii,
            polydispersity=v["polydispersity"],
            size_ratio=v["size_ratio"],
            seed=v["seed"],
            phi_init=v["phi_init"],
            growth_rate=v["growth_rate"],
            stop_pressure=v["stop_pressure"],
            target_phi=v["target_phi"],
            max_collisions=args.max_collisions,
            max_time=args.max_time,
            checkpoint=str(ckpt),
            checkpoint_interval=args.checkpoint_interval,
            resume=args.resume,
            progress=not args.quiet,
            final_growth_rate=v["final_growth_rate"],
            final_pressure=v["final_pressure"],
        )
    except (ValueError, TypeError) as exc:
        raise _as_option_error(exc) from None
    except KeyboardInterrupt:
        written = ckpt.exists() and (args.resume or ckpt.stat().st_mtime_ns != old_ckpt)
        where = (
            f"checkpoint in {ckpt} (continue with --resume)"
            if written
            else "no checkpoint was written yet (interrupted before the first window)"
        )
        print(f"coordinon generate: interrupted; {where}", file=sys.stderr)
        return 130
    packing.write(out)
    with contextlib.suppress(FileNotFoundError):
        os.unlink(ckpt)
    info = packing.info
    reason = info["stop_reason"]
    print(
        f"coordinon generate: stopped: {reason} ({STOP_REASONS.get(reason, '')}); N={packing.n} "
        f"phi={packing.packing_fraction:.6f} p={info['reduced_pressure']:.4e} "
        f"collisions={info['collisions']} wall={info['wall_time_s']:.1f}s max_overlap={info['max_overlap']:.2e} "
        f"-> {out}",
        file=sys.stderr,
    )
    return 0
