"""Off-screen pyvista snapshots of a packing.

Spheres are coloured by a per-particle quantity (mechanical contacts Z_i by
default), rattlers are drawn grey, and force chains are tubes between contact
centres with radius proportional to |F_n| (relaxed packings only).

Rendering needs no display: VTK opens an EGL (or OSMesa) context.  On Linux
this needs the system libraries ``libEGL.so.1`` with a Mesa EGL driver
(Debian/Ubuntu packages ``libegl1`` and ``libegl-mesa0``) or, for VTK builds
that use OSMesa, ``libOSMesa.so`` (package ``libosmesa6``).  If no context can
be created, :func:`render` raises :class:`RenderError` naming them.

The render window class is picked before VTK opens one, so that a machine
without a display prints nothing: VTK's default X window would first try the
X server and log ``bad X server connection`` before falling back.  Each
candidate (:data:`WINDOWS`) is tried in a child process and the first that
renders is set as ``VTK_DEFAULT_OPENGL_WINDOW`` for this process; a value the
user set is kept as it is.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from ._checks import check_positive

#: Quantities that ``color`` may name.
COLOR_KEYS = ("Z", "z", "radius", "ws", "rattler", "none")

#: Off-screen render windows tried in order on a machine without a display (``DISPLAY`` unset);
#: with a display, VTK's default window is tried first.
WINDOWS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")

_PROBE = r"""
import pyvista as pv
p = pv.Plotter(off_screen=True, window_size=(16, 16))
p.add_mesh(pv.Sphere())
img = p.screenshot(return_img=True)
p.close()
assert img is not None and img.shape[:2] == (16, 16)
print(type(p.ren_win).__name__ if p.ren_win is not None else "closed")
"""

_PROBED: list = []


class RenderError(RuntimeError):
    """Off-screen rendering could not start (missing system OpenGL/EGL/OSMesa library)."""


_HELP = (
    "off-screen rendering could not start. VTK needs an EGL or OSMesa OpenGL context: install the "
    "system library libEGL.so.1 with a Mesa EGL driver (Debian/Ubuntu: apt-get install libegl1 "
    "libegl-mesa0) or libOSMesa.so (apt-get install libosmesa6), then retry"
)


def check_rendering(timeout: float = 60.0) -> None:
    """Try a tiny off-screen render in a child process (VTK can crash the process when no
    OpenGL context exists, so the probe must not run in this one).

    Raises
    ------
    RenderError
        With the name of the system library that is needed.
    """
    if _PROBED:
        return
    key = "VTK_DEFAULT_OPENGL_WINDOW"
    if os.environ.get(key):
        candidates = [os.environ[key]]
    else:
        candidates = ([None] if os.environ.get("DISPLAY") else []) + list(WINDOWS)
    failures = []
    for window in candidates:
        env = dict(os.environ)
        if window is not None:
            env[key] = window
        try:
            res = subprocess.run(
                [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout, env=env
            )
        except subprocess.TimeoutExpired:
            failures.append(f"{window or 'default window'}: probe timed out after {timeout:.0f} s")
            continue
        if res.returncode == 0:
            if window is not None:
                os.environ[key] = window
            _PROBED.append(window)
            return
        tail = (res.stderr or "").strip().splitlines()[-1:] or [""]
        failures.append(f"{window or 'default window'}: exit status {res.returncode}: {tail[0][:160]}")
    raise RenderError(f"{_HELP} (tried {'; '.join(failures)})")


def _particle_scalars(packing, color, coord, quad):
    n = packing.n
    if color == "Z":
        return coord.counts.astype(np.float64), "Z_i"
    if color == "z":
        return _counts_within(packing, coord.dr, coord.contact_tol), "z_i"
    if color == "radius":
        return packing.radii.copy(), "radius"
    if color == "ws":
        return quad.ws, "w^s"
    if color == "rattler":
        return coord.rattler.astype(np.float64), "rattler"
    return np.zeros(n), None


def _counts_within(packing, dr, tol):
    from hardpack import near_pairs

    i, j, _, _ = near_pairs(packing.positions, packing.radii, packing.box, dr + tol)
    return (np.bincount(i, minlength=packing.n) + np.bincount(j, minlength=packing.n)).astype(np.float64)


#: Image formats by file suffix (the format follows the suffix; any other suffix is an error).
IMAGE_FORMATS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg"}


def _image_format(path) -> str:
    """The image format of ``path`` from its suffix; ValueError naming the suffix and the known ones."""
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in IMAGE_FORMATS:
        raise ValueError(
            f"output: {str(path)!r} has suffix {suffix!r}; images are written as PNG (.png) or "
            f"JPEG (.jpg, .jpeg), chosen by the suffix"
        )
    return IMAGE_FORMATS[suffix]


def render(
    packing,
    path=None,
    *,
    color: str = "Z",
    forces: bool = False,
    window_size=(800, 800),
    sphere_resolution: int = 12,
    tube_scale: float = 0.25,
    rattler_color="lightgrey",
    contact_tol: float = 1e-6,
    cmap: str = "viridis",
    show_scalar_bar: bool = True,
    sphere_scale: float | None = None,
):
    """Render a packing off-screen and optionally write a PNG.

    Parameters
    ----------
    packing : hardpack.Packing or path
    path : str or os.PathLike, optional
        Image written atomically; the suffix picks the format (:data:`IMAGE_FORMATS`:
        ``.png`` PNG, ``.jpg``/``.jpeg`` JPEG), any other suffix is a ValueError
        raised before rendering.
    color : {"Z", "z", "radius", "ws", "rattler", "none"}
        Per-particle colour: mechanical contacts, geometrical neighbours
        (Δr = 0.04), radius, w^s, rattler flag, or uniform.
    forces : bool
        Draw force chains as tubes of radius ∝ |F_n| (needs a contact table
        with ``fn``); the largest force gets radius ``tube_scale`` × mean radius.
    window_size : (int, int)
        Image width and height in pixels.
    sphere_resolution : int
        Angular resolution of each sphere.
    contact_tol : float
        Contact tolerance used for ``Z`` and rattlers of hard-sphere packings.
    sphere_scale : float, optional
        Drawn sphere radius / true radius (default 1, or 0.4 with ``forces`` so
        that the chains inside the packing are visible).

    Returns
    -------
    ndarray, shape (height, width, 3), uint8
        The image.

    Raises
    ------
    ValueError
        Unknown ``color``, ``forces`` without a force table, bad sizes, an unknown image suffix.
    RenderError
        Rendering cannot start (message names the missing system library).
    """
    from ._checks import as_packing
    from .coordination import Coordination

    if color not in COLOR_KEYS:
        raise ValueError(f"color: expected one of {COLOR_KEYS}, got {color!r}")
    image_format = None if path is None else _image_format(path)
    w, h = (int(x) for x in window_size)
    if w < 16 or h < 16 or w > 8192 or h > 8192:
        raise ValueError(f"window_size: expected two integers in [16, 8192], got {window_size!r}")
    check_positive("tube_scale", tube_scale)
    if sphere_scale is None:
        sphere_scale = 0.4 if forces else 1.0
    check_positive("sphere_scale", sphere_scale)
    p = as_packing(packing)
    if forces and (p.contacts is None or "fn" not in p.contacts):
        raise ValueError(
            "forces: this packing has no contact table with normal forces 'fn'; "
            "relax it first (coordinon relax) or drop --forces"
        )
    check_rendering()
    import pyvista as pv

    coord = Coordination(contact_tol=contact_tol).compute(p)
    quad = None
    if color == "ws":
        from .voronoi import VoronoiQuadrature

        quad = VoronoiQuadrature(n_directions=200).compute(p)
    scal, label = _particle_scalars(p, color, coord, quad)

    pv.global_theme.multi_samples = 1
    try:
        pl = pv.Plotter(off_screen=True, window_size=(w, h))
    except Exception as exc:  # pragma: no cover - depends on system libraries
        raise RenderError(f"{_HELP} ({exc})") from exc
    pl.set_background("white")
    res = int(sphere_resolution)
    sphere = pv.Sphere(radius=1.0, theta_resolution=res, phi_resolution=res)
    live = ~coord.rattler
    for mask, is_ratt in ((live, False), (coord.rattler, True)):
        if not mask.any():
            continue
        cloud = pv.PolyData(p.positions[mask])
        cloud["radius"] = p.radii[mask] * sphere_scale
        cloud["value"] = scal[mask]
        glyphs = cloud.glyph(geom=sphere, scale="radius", orient=False)
        if is_ratt or label is None:
            pl.add_mesh(glyphs, color=rattler_color if is_ratt else "tan", opacity=0.5 if is_ratt else 1.0)
        else:
            lo, hi = float(scal[live].min()), float(scal[live].max())
            pl.add_mesh(
                glyphs,
                scalars="value",
                cmap=cmap,
                clim=(lo, hi if hi > lo else lo + 1.0),
                show_scalar_bar=show_scalar_bar,
                scalar_bar_args={
                    "title": label,
                    "vertical": True,
                    "position_x": 0.9,
                    "position_y": 0.1,
                    "width": 0.06,
                    "height": 0.5,
                },
            )
    if forces:
        from hardpack.box import minimum_image

        from .coordination import force_contacts

        i, j, f = force_contacts(p)
        if i.size:
            a = p.positions[i]
            b = a + minimum_image(p.positions[j] - a, p.box)
            pts = np.empty((2 * i.size, 3))
            pts[0::2], pts[1::2] = a, b
            lines = np.column_stack([np.full(i.size, 2), 2 * np.arange(i.size), 2 * np.arange(i.size) + 1]).ravel()
            net = pv.PolyData(pts, lines=lines)
            fmax = float(f.max())
            fmin = max(float(f.min()), fmax * 1e-3)
            net["force"] = np.repeat(np.maximum(f, fmin), 2)
            rmax = tube_scale * float(p.radii.mean())
            # VTK varies the radius linearly from r0 at fmin to r0·factor at fmax; r0 = rmax·fmin/fmax
            # and factor = fmax/fmin make it exactly proportional to |F|.
            tubes = net.tube(
                radius=rmax * fmin / fmax, scalars="force", radius_factor=fmax / fmin, n_sides=8, capping=False
            )
            pl.add_mesh(tubes, color="firebrick")
    pl.camera_position = "iso"
    pl.camera.zoom(1.1)
    try:
        img = pl.screenshot(return_img=True)
    except Exception as exc:  # pragma: no cover
        raise RenderError(f"{_HELP} ({exc})") from exc
    finally:
        pl.close()
    img = np.asarray(img)[..., :3]
    if path is not None:
        import matplotlib.image

        from hardpack.atomic import atomic_path

        with atomic_path(path) as tmp:
            matplotlib.image.imsave(tmp, img, format=image_format)  # JPEG through Pillow (matplotlib's)
    return img
