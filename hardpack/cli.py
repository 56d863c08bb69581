"""The ``coordinon`` command and hardpack's subcommands (generate, info, export).

Subcommands are found through the ``coordinon.commands`` entry-point group
(see ``pyproject.toml``): each entry is a function ``register(subparsers)``
that adds one parser and sets its ``func`` default to a callable taking the
parsed arguments and returning an exit status.  hardpack therefore never
imports relax or compare.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from importlib.metadata import entry_points

import numpy as np

from ._version import __version__

_BUILTIN = ("generate", "info", "export", "scenes")


def _load_commands(sub):
    seen = set()
    for ep in sorted(entry_points(group="coordinon.commands"), key=lambda e: e.name):
        if ep.name in seen:
            continue
        try:  # a broken plug-in must not take the other subcommands down
            ep.load()(sub)
        except (ImportError, AttributeError) as exc:
            print(f"coordinon: warning: subcommand {ep.name!r} unavailable ({exc})", file=sys.stderr)
            continue
        seen.add(ep.name)
    # Running from a source tree without installation: at least hardpack's own commands.
    module = sys.modules[__name__]
    for name in _BUILTIN:
        if name not in seen and name not in sub.choices:
            try:
                getattr(module, f"register_{name}")(sub)
            except ImportError as exc:
                print(f"coordinon: warning: subcommand {name!r} unavailable ({exc})", file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coordinon", description="Make and measure random sphere packings (hardpack -> relax -> compare)."
    )
    parser.add_argument("--version", action="version", version=f"coordinon {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _load_commands(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler below
        return status
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`coordinon info ... | head`): stop quietly, as cat or grep do;
        # stdout goes to /dev/null so that the interpreter's final flush does not complain
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, the status of a command a closed pipe stopped
    except (ValueError, TypeError, OSError) as exc:
        # OSError covers FileNotFoundError, FileExistsError, IsADirectoryError, PermissionError, ...;
        # the message names the path (its filename, if the OS error carries one)
        print(f"coordinon {args.command}: error: {exc}", file=sys.stderr)
        return 2


# ---------------------------------------------------------------- generate
def register_generate(sub) -> None:
    from .generator_cli import add_arguments, run

    p = sub.add_parser(
        "generate",
        help="jam hard spheres with Lubachevsky–Stillinger event-driven MD",
        description="Lubachevsky–Stillinger jamming of hard spheres in a periodic box.",
    )
    add_arguments(p)
    p.set_defaults(func=run)


# -------------------------------------------------------------------- info
def _info_dict(packing) -> dict:
    from .neighbors import near_pairs
    from .rattlers import coordination, find_rattlers

    out = {
        "N": packing.n,
        "box": packing.box.tolist(),
        "phi": packing.packing_fraction,
        "radius_min": float(packing.radii.min()),
        "radius_max": float(packing.radii.max()),
        "radius_mean": float(packing.radii.mean()),
    }
    for key in (
        "reduced_pressure",
        "stop_reason",
        "collisions",
        "wall_time_s",
        "seed",
        "max_overlap",
        "coordinon_version",
        "generator",
    ):
        if key in packing.info:
            out[key] = packing.info[key]
    if packing.contacts is not None:
        out["contacts"] = int(packing.contacts["i"].shape[0])
        out.update(
            {
                f"contacts.{k}": v
                for k, v in packing.contacts_attrs.items()
                if isinstance(v, (int, float, str, bool, np.generic))
            }
        )
    try:
        i, j, gap, _ = near_pairs(packing.positions, packing.radii, packing.box, 1e-9)
        ratt = find_rattlers(packing.n, i, j, 4)
        z, _ = coordination(packing.n, i, j, ratt)
        out["Z_gap1e-9"] = z
        out["rattlers_gap1e-9"] = int(ratt.sum())
        out["min_gap_relative"] = float(gap.min()) if gap.size else None
    except ValueError as exc:  # box smaller than twice the search radius: say so, do not guess
        out["Z_gap1e-9"] = f"not computed ({exc})"
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in out.items()}


def _cmd_info(args) -> int:
    from .io import read

    for path in args.files:
        packing = read(path)
        d = _info_dict(packing)
        if args.json:
            d["file"] = str(path)
            d["info"] = {k: v for k, v in packing.info.items() if not isinstance(v, np.ndarray)}
            print(json.dumps(d, default=str))
            continue
        print(f"{path}")
        for k, v in d.items():
            print(f"  {k:24s} {v:.10g}" if isinstance(v, float) else f"  {k:24s} {v}")
        arrays = [k for k, v in packing.info.items() if isinstance(v, np.ndarray)]
        if arrays:
            print(f"  {'provenance arrays':24s} {', '.join(arrays)}")
        if args.provenance:
            for k, v in packing.info.items():
                if not isinstance(v, np.ndarray):
                    print(f"  info.{k:19s} {v}")
    return 0


def register_info(sub) -> None:
    p = sub.add_parser("info", help="summarise packing files: φ, N, pressure, collisions, provenance")
    p.add_argument("files", nargs="+", help="packing files (.h5, .extxyz, .xyzd)")
    p.add_argument("--json", action="store_true", help="one JSON object per file")
    p.add_argument("--provenance", action="store_true", help="print every provenance entry")
    p.set_defaults(func=_cmd_info)


# ------------------------------------------------------------------ export
def _cmd_export(args) -> int:
    from .atomic import check_writable
    from .io import read, write
    from .neighbors import check_overlaps

    packing = read(args.input)
    check_overlaps(packing.positions, packing.radii, packing.box, what=str(args.input))
    check_writable(args.output, "--output")
    kwargs = {}
    if args.output.lower().endswith(".data"):
        kwargs["density"] = args.density
    write(packing, args.output, **kwargs)
    print(f"wrote {args.output} (N={packing.n}, phi={packing.packing_fraction:.6f})")
    return 0


def register_export(sub) -> None:
    p = sub.add_parser("export", help="export a packing: LAMMPS data (.data), extended XYZ (.extxyz), .h5")
    p.add_argument("input", help="packing file")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="output path; the suffix picks the format (.data = LAMMPS atom_style sphere, .extxyz, .h5)",
    )
    p.add_argument(
        "--density",
        type=float,
        default=1.0,
        help="LAMMPS: mass density of every sphere (default 1.0, mass per length³)",
    )
    p.set_defaults(func=_cmd_export)


# ------------------------------------------------------------------ scenes
def _cmd_scenes(args) -> int:
    from . import builtin

    for kind, title in (
        ("scene", "scenes (coordinon relax NAME)"),
        ("sweep", "sweeps (coordinon sweep NAME)"),
        ("packing", "packings (coordinon relax SCENE --input NAME)"),
    ):
        print(f"built-in {title}, in {builtin.folder(kind)}:")
        for name in builtin.names(kind):
            print(f"  {name:20s} {builtin.summary(builtin.resolve(kind, name))}")
    return 0


def register_scenes(sub) -> None:
    p = sub.add_parser(
        "scenes",
        help="list the built-in scenes, sweep files and shipped packings, one line each",
        description="List the scenes, sweep files and small packings that come with coordinon; "
        "each can be given by name where a file is asked for.",
    )
    p.set_defaults(func=_cmd_scenes)
