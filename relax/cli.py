"""``coordinon relax`` and ``python -m relax`` (kept light: numba loads only when a command runs).

Exit status: 0 converged; 3 finished without reaching static equilibrium (the
output file is still written, with ``info["converged"] = False``); 2 bad input
(scene, packing, unwritable output, missing or foreign checkpoint) or a run
stopped because it left physics; 130 interrupted by SIGINT (Ctrl-C), 143 by
SIGTERM (``kill``, ``timeout``, SLURM): in both cases the checkpoint holds the
state of the last chunk boundary and ``--resume`` continues bit for bit.

Output names: ``-o`` for one μ; otherwise ``<outdir>/<scene name>_mu<μ>.h5``
with μ written by Python's ``format(mu, "g")`` (``rcp-line_mu0.001.h5``).
The checkpoint of an output ``X.h5`` is ``X.h5.ckpt.h5`` (the shared checkpoint layout,
docs/file-format.md "Checkpoint files"; the LS generator names its checkpoints the same way).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path


def parse_mu_list(text: str) -> list[float]:
    """``"0,0.001,0.1"`` -> [0.0, 0.001, 0.1]; every μ finite and ≥ 0."""
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            mu = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--mu: {part!r} is not a number (use e.g. --mu 0,0.01,0.1)") from None
        if not (mu >= 0 and mu < float("inf")):
            raise argparse.ArgumentTypeError(f"--mu: friction coefficients must be finite and >= 0, got {part}")
        out.append(mu)
    if not out:
        raise argparse.ArgumentTypeError("--mu: give at least one value")
    return out


def _threads_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--threads: expected an integer >= 1, got {text!r}")
    return n


def output_name(scene, mu: float, outdir=".") -> Path:
    """Default output path ``<outdir>/<scene name>_mu<μ:g>.h5``."""
    return Path(outdir) / f"{scene.name}_mu{format(mu, 'g')}.h5"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene",
        help="scene file (TOML) or built-in scene name, e.g. rcp-line or scenes/rcp-line.toml "
        "(`coordinon scenes` lists the built-in ones)",
    )
    p.add_argument(
        "--mu", type=parse_mu_list, default=None, help="friction coefficient(s), comma separated (default: the scene's)"
    )
    p.add_argument(
        "--input",
        default=None,
        help="start from this packing file (or built-in packing name, e.g. ls_n300_s1) instead of the scene's input",
    )
    p.add_argument("-o", "--output", default=None, help="output packing (.h5); one μ only")
    p.add_argument("--outdir", default=".", help="folder for default output names (<scene>_mu<mu>.h5)")
    p.add_argument("--resume", action="store_true", help="continue from the output's checkpoint")
    p.add_argument("--checkpoint", default=None, help="checkpoint path (default: <output>.ckpt.h5)")
    p.add_argument("--max-steps", type=int, default=None, help="override stop.max_steps")
    p.add_argument(
        "--threads",
        type=_threads_arg,
        default=None,
        help="threads of the step kernel (default: all cores of this process's affinity from "
        "4000 grains on, or 1 while that measures faster; else 1); the results are the same bits "
        "for any number",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def run_command(args) -> int:
    from hardpack import read
    from hardpack.atomic import check_writable
    from hardpack.builtin import resolve

    from .checkpoint import CHECKPOINT_SUFFIX
    from .driver import RunInterrupted, run
    from .scene import Scene

    scene = Scene.from_toml(args.scene)
    mus = args.mu if args.mu is not None else [scene.mu]
    if args.output is not None and len(mus) > 1:
        raise ValueError("-o/--output takes one μ; for a series use --outdir (names <scene>_mu<mu>.h5)")
    if args.checkpoint is not None and len(mus) > 1:
        raise ValueError("--checkpoint takes one μ; a series uses <output>.ckpt.h5 per μ")
    if not Path(args.outdir).is_dir():
        raise FileNotFoundError(f"--outdir {args.outdir!r} does not exist; create it first")
    # every output and checkpoint path is checked before any work
    jobs = []
    for mu in mus:
        out = Path(args.output) if args.output is not None else output_name(scene, mu, args.outdir)
        ckpt = Path(args.checkpoint) if args.checkpoint else out.with_name(out.name + CHECKPOINT_SUFFIX)
        check_writable(out, "--output" if args.output is not None else "output")
        check_writable(ckpt, "--checkpoint" if args.checkpoint else "checkpoint")
        if args.resume and not ckpt.is_file():
            if len(mus) > 1 and _converged(out):
                print(f"relax: {out}: converged before; skipped (no checkpoint to resume)", file=sys.stderr)
                continue
            old = out.with_name(out.name + ".ckpt.npz")
            if not args.checkpoint and old.is_file():
                # the name an older coordinon gave its numpy checkpoints: say why it is not continued
                raise FileNotFoundError(
                    f"--resume: no checkpoint {str(ckpt)!r}; {str(old)!r} is a checkpoint of an "
                    "older coordinon version (numpy .npz), which cannot be resumed: delete it "
                    "and run without --resume to start afresh"
                )
            raise FileNotFoundError(
                f"--resume: no checkpoint {str(ckpt)!r} to resume from (a run leaves one "
                "when it is interrupted or stops unconverged); run without --resume "
                "to start afresh"
            )
        jobs.append((mu, out, ckpt))
    packing = read(resolve("packing", args.input)) if args.input is not None else None
    status = 0
    for mu, out, ckpt in jobs:
        try:
            with _sigterm_interrupts(RunInterrupted):
                result = run(
                    scene,
                    packing.copy() if packing is not None else None,
                    mu=mu,
                    checkpoint=ckpt,
                    resume=args.resume,
                    progress=not args.quiet,
                    max_steps=args.max_steps,
                    source=args.input,
                    threads=args.threads,
                )
        except RunInterrupted as exc:
            name = signal.Signals(exc.signum).name
            where = f" at step {exc.steps}" if exc.steps is not None else ""
            saved = (
                f"; state saved to {exc.checkpoint}: continue with --resume" if exc.checkpoint else "; nothing saved"
            )
            print(f"relax: {out}: interrupted by {name}{where}{saved}", file=sys.stderr)
            return 128 + exc.signum
        result.info["scene"] = str(args.scene)
        result.write(out)
        threads = ""
        if result.info["threads"] > 1:
            done = max(1, int(result.info["steps"]))
            threads = f" threads={result.info['threads']} ({result.info['steps_multithreaded'] / done:.0%} of steps)"
        print(
            f"{out}: mu={mu:g} phi={result.packing_fraction:.5f} Z={result.info['Z']:.4f} "
            f"converged={result.info['converged']}{threads}"
        )
        if not result.info["converged"]:
            print(
                f"relax: {out}: did NOT reach static equilibrium ({result.info['stop_reason']}); "
                f"continue with --resume",
                file=sys.stderr,
            )
            status = 3
    return status


def _converged(out: Path) -> bool:
    """True if ``out`` is a relax output marked converged."""
    if not out.is_file():
        return False
    from hardpack import read

    try:
        return bool(read(out).info.get("converged", False))
    except (OSError, ValueError, KeyError):
        return False


class _sigterm_interrupts:
    """While active (main thread only), SIGTERM raises ``exc_type(SIGTERM)`` like Ctrl-C raises
    KeyboardInterrupt; :func:`relax.run` defers both to its next chunk boundary and checkpoints."""

    def __init__(self, exc_type):
        self.exc_type = exc_type
        self.old = None

    def _handler(self, signum, frame):
        raise self.exc_type(signum)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)
        return False


def register(subparsers) -> None:
    """Add ``coordinon relax``."""
    p = subparsers.add_parser(
        "relax",
        help="relax a packing with Hertz–Mindlin friction as a scene prescribes",
        description="Drive a packing to static equilibrium (scene file, friction μ).",
    )
    add_arguments(p)
    p.set_defaults(func=run_command)


def main(argv=None) -> int:
    """``python -m relax SCENE --mu 0,0.1,1`` (the per-μ series)."""
    from .scene import SceneError

    p = argparse.ArgumentParser(
        prog="python -m relax", description="Relax a packing at one or several friction coefficients μ."
    )
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run_command(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (SceneError, ValueError, TypeError, OSError) as exc:
        # OSError: FileNotFoundError, IsADirectoryError, PermissionError, ... (the message names the path)
        print(f"relax: error: {exc}", file=sys.stderr)
        return 2
