"""Subcommands ``coordinon analyze``, ``coordinon report`` and ``coordinon render``.

Registered through the ``coordinon.commands`` entry points; this module imports
only the standard library at load time (numba, freud and pyvista are imported
inside the commands).
"""

from __future__ import annotations

import json
import sys


def _common(p):
    p.add_argument(
        "--dr",
        type=float,
        default=0.04,
        help="Δr of the geometrical coordination z = g_z(Δr), Eq. (dgz) (default 0.04)",
    )
    p.add_argument(
        "--contact-tol",
        type=float,
        default=1e-6,
        help="relative gap (r_ij - σ_ij)/σ_ij up to which two spheres count as touching, for Z "
        "without a contact table, g_z(0) and the rattlers (default 1e-6; `coordinon info` "
        "counts contacts at 1e-9, its Z_gap1e-9)",
    )
    p.add_argument(
        "--directions",
        type=int,
        default=400,
        help="quadrature directions for Eq. (vor1) (default 400, ~0.1%% error per cell)",
    )
    p.add_argument("--min-contacts", type=int, default=4, help="rattler rule (default 4)")
    p.add_argument("--h-z", type=float, default=1e-3, help="h_z of Eq. (g) for the compactivity estimate")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")


def _warn_to_stderr(command):
    """Show analysis warnings as ``coordinon COMMAND: warning: ...`` lines (not Python's file:line form)."""
    import warnings

    from .analyze import NoContactsWarning

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"coordinon {command}: warning: {message}", file=sys.stderr, flush=True)

    warnings.showwarning = show
    warnings.simplefilter("always", NoContactsWarning)  # once per file, not once per code line


def _kwargs(args):
    return dict(
        dr=args.dr,
        contact_tol=args.contact_tol,
        n_directions=args.directions,
        min_contacts=args.min_contacts,
        h_z=args.h_z,
        progress=not args.quiet,
    )


def _cmd_analyze(args) -> int:
    from .analyze import analyze, format_table, json_safe

    _warn_to_stderr("analyze")
    rows = []
    for path in args.files:
        row = analyze(path, **_kwargs(args), threads=args.threads)
        rows.append(row)
        if args.json:
            print(json.dumps(json_safe(row), allow_nan=False), flush=True)
    if not args.json:
        print(format_table(rows))
        print(_settings_line(args))
    return 0


def _settings_line(args) -> str:
    """What the table counted: the contact tolerance and Δr, said under every table."""
    return (
        f"contacts: relative gap <= {args.contact_tol:g} (--contact-tol; Z from the forces where the file "
        f"has a contact table), z = g_z({args.dr:g}), rattlers: fewer than {args.min_contacts} contacts "
        "with non-rattlers"
    )


def register_analyze(sub) -> None:
    p = sub.add_parser(
        "analyze",
        help="measure Z, z, rattlers, Voronoi volumes, <w^s>, X (one row per file)",
        description="Measure packings against the theory of random packings (Song, Wang, Makse). "
        "Two spheres touch when their relative gap is at most --contact-tol "
        "(1e-6 by default); the table ends with the settings it used.",
    )
    p.add_argument("files", nargs="+", help="packing files (.h5, .extxyz, .xyzd)")
    p.add_argument(
        "--json",
        action="store_true",
        help='one JSON object per line and file instead of a table (nan → null, inf → "inf")',
    )
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads of the parallel stages (default: every core this process may use); results do not depend on it",
    )
    _common(p)
    p.set_defaults(func=_cmd_analyze)


def _cmd_report(args) -> int:
    from .report import write_report

    _warn_to_stderr("report")
    kw = _kwargs(args)
    h_z = kw.pop("h_z")
    progress = kw.pop("progress")
    index = write_report(args.files, args.output, snapshots=not args.no_snapshots, progress=progress, h_z=h_z, **kw)
    print(f"wrote {index}")
    return 0


def register_report(sub) -> None:
    p = sub.add_parser("report", help="HTML report with phase diagram, g_z curves, Voronoi histograms, snapshots")
    p.add_argument("files", nargs="+", help="packing files")
    p.add_argument("-o", "--output", required=True, help="output folder (created if missing)")
    p.add_argument("--no-snapshots", action="store_true", help="skip the pyvista snapshots")
    _common(p)
    p.set_defaults(func=_cmd_report)


def _cmd_render(args) -> int:
    from .render import RenderError, render

    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size: expected WIDTHxHEIGHT such as 800x800, got {args.size!r}") from None
    try:
        render(
            args.file,
            args.output,
            color=args.color,
            forces=args.forces,
            window_size=(w, h),
            contact_tol=args.contact_tol,
        )
    except RenderError as exc:
        print(f"coordinon render: error: {exc}", file=sys.stderr)
        return 3
    print(f"wrote {args.output}")
    return 0


def register_render(sub) -> None:
    p = sub.add_parser("render", help="off-screen pyvista snapshot (spheres coloured by Z, force chains)")
    p.add_argument("file", help="packing file")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="image path; the suffix picks the format: .png (PNG), .jpg or .jpeg (JPEG)",
    )
    p.add_argument(
        "--color",
        default="Z",
        choices=("Z", "z", "radius", "ws", "rattler", "none"),
        help="per-sphere colour (default Z)",
    )
    p.add_argument("--forces", action="store_true", help="draw force chains (needs a relaxed packing)")
    p.add_argument("--size", default="800x800", help="image size WIDTHxHEIGHT in pixels (default 800x800)")
    p.add_argument("--contact-tol", type=float, default=1e-6, help="hard-sphere contact tolerance")
    p.set_defaults(func=_cmd_render)
