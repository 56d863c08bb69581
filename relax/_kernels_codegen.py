"""Effect-set specialisation of the relax kernels through generated source files.

Why files.  The step kernel and the pair loop are specialised per effect set
(friction, rolling, damping law, ...) by compile-time constants, so that an
absent effect has no code, no branch and no memory in the hot loop.  numba
freezes module globals as constants exactly like closure variables, but it
can cache (``cache=True``) only functions defined at module level in a real
file: closures built per effect set were recompiled by every process
(10–12 s for each ``coordinon relax`` run).  So each effect set gets its own
small module, written once from a template:

- the templates are ordinary modules of this package, ``relax/_tpl_step.py``
  (the step kernel), ``relax/_tpl_pairs.py`` (the contact laws and the serial
  pair loop) and ``relax/_tpl_ppairs.py`` (the multi-threaded pair loop), whose
  first lines hold a block of flag assignments (``FRIC = False`` ...) between
  two marker comments;
- :func:`kernel_module` copies a template with that block replaced by the
  requested flags to ``<kernel dir>/<kind>_<flags>.py`` (only if the text
  differs from what is there, atomically, so concurrent processes agree and
  the file's time stamp, which numba's cache index checks, stays put) and
  imports it.  numba then caches its functions like any other module's.

The generated text also carries a hash of every source the kernels depend on
(the templates, the neighbour-list and geometry kernels, the numba flags): numba's cache
checks only the time stamp of the file that defines a function, not of the
functions it calls, so a change in any of those sources rewrites the
generated files and thereby invalidates their cache entries.

The kernel dir is ``$NUMBA_CACHE_DIR/coordinon_kernels`` when that variable
is set, else ``relax/__pycache__/kernels`` beside this file when writable,
else ``~/.cache/coordinon/kernels`` (``$XDG_CACHE_HOME`` if set).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_BEGIN = "# ---- effect flags (begin): relax._kernels_codegen replaces this block ----"
_END = "# ---- effect flags (end) ----"
# sources whose change must invalidate the cached kernels (package/glob pattern): the templates, the
# kernels they call (the neighbour list, hardpack's geometry primitives), the argument tuples, the flags
_DEPENDS = (
    "relax/_tpl_*.py",
    "relax/_kernels_*.py",
    "hardpack/_numba.py",
    "hardpack/geometry.py",
    "hardpack/_geometry*.py",
)
# flags of each kernel kind, in file-name order: (name, letter)
_FLAGS = {
    "step": (
        ("FRIC", "f"),
        ("ROLL", "r"),
        ("RSPR", "k"),
        ("DMODE", "d"),
        ("BG", "b"),
        ("LOCAL", "l"),
        ("SERVO", "s"),
        ("GRAV", "g"),
        ("FIRE", "i"),
        ("PAR", "p"),
    ),
    "pairs": (("FRIC", "f"), ("ROLL", "r"), ("RSPR", "k"), ("DMODE", "d"), ("REC", "c")),
    # the multi-threaded pair loop (relax/_tpl_ppairs.py), used by the step kernels with PAR
    "ppairs": (("FRIC", "f"), ("ROLL", "r"), ("RSPR", "k"), ("DMODE", "d")),
}
#: flags with more than two values: the normal damping law, and the rolling spring (1) or spring
#: and dashpot (2)
_INT_FLAGS = ("DMODE", "RSPR")
_MODULES: dict = {}
_DIR: Path | None = None
_HASH: str | None = None


def _sources_hash() -> str:
    global _HASH
    if _HASH is None:
        import hardpack

        roots = {"relax": _HERE, "hardpack": Path(hardpack.__file__).resolve().parent}
        h = hashlib.sha256()
        for pattern in _DEPENDS:
            pkg, name = pattern.split("/")
            for path in sorted(roots[pkg].glob(name)):
                h.update(f"{pkg}/{path.name}".encode())
                h.update(path.read_bytes())
        _HASH = h.hexdigest()[:20]
    return _HASH


def _writable_dir(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-"):
            pass
        return True
    except OSError:
        return False


def kernel_dir() -> Path:
    """The folder of the generated kernel modules (created on first use; see the module docstring).

    Raises
    ------
    OSError
        If none of the candidate folders is writable (the message names them).
    """
    global _DIR
    if _DIR is not None:
        return _DIR
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        candidates = [Path(env) / "coordinon_kernels"]
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        candidates = [_HERE / "__pycache__" / "kernels", Path(xdg) / "coordinon" / "kernels"]
    for c in candidates:
        if _writable_dir(c):
            _DIR = c
            return c
    raise OSError(
        f"relax kernels: no writable folder for the generated kernel modules "
        f"(tried {', '.join(map(str, candidates))}); set NUMBA_CACHE_DIR to a writable folder"
    )


def module_text(kind: str, flags: dict) -> str:
    """The source of the specialised module: the template with its flag block replaced.

    Parameters
    ----------
    kind : {"step", "pairs", "ppairs"}
    flags : dict
        Every flag of ``kind`` (see ``_FLAGS``): bool, or int for ``DMODE`` and ``RSPR``.
    """
    template = (_HERE / f"_tpl_{kind}.py").read_text()
    head, rest = template.split(_BEGIN + "\n", 1)
    _, tail = rest.split(_END + "\n", 1)
    block = "".join(f"{name} = {flags[name]!r}\n" for name, _ in _FLAGS[kind])
    stamp = (
        f"# Generated by relax._kernels_codegen from relax/_tpl_{kind}.py; do not edit.\n# sources {_sources_hash()}\n"
    )
    return stamp + head + _BEGIN + "\n" + block + _END + "\n" + tail


def _write_if_changed(path: Path, text: str) -> None:
    try:
        if path.read_text() == text:
            return
    except OSError:
        pass
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def kernel_module(kind: str, **flags):
    """Import (generating if needed) the module of kernel ``kind`` specialised to ``flags``.

    Parameters
    ----------
    kind : {"step", "pairs", "ppairs"}
    **flags
        Lower-case flag names: step ``fric, roll, rspr, dmode, bg, local, servo, grav, fire, par``;
        pairs ``fric, roll, rspr, dmode, rec``; ppairs ``fric, roll, rspr, dmode`` (``rspr``: 1 the
        rolling resistance is the elastic–plastic spring, not the constant torque; 2 the spring
        with its dashpot).

    Returns
    -------
    module
        ``step``: defines ``chunk``; ``pairs``: ``pair_forces`` and the inlined laws
        ``pair_law``, ``wall_law``, ``normal_eta``; ``ppairs``: the multi-threaded
        ``pair_forces``, ``cross_structure``, ``work_arrays``.
    """
    spec_flags = _FLAGS[kind]
    names = {name.lower() for name, _ in spec_flags}
    if set(flags) != names:
        raise TypeError(f"kernel_module({kind!r}): flags must be exactly {sorted(names)}, got {sorted(flags)}")
    values = {
        name: (int(flags[name.lower()]) if name in _INT_FLAGS else bool(flags[name.lower()])) for name, _ in spec_flags
    }
    tag = "".join(f"{letter}{int(values[name])}" for name, letter in spec_flags)
    key = (kind, tag)
    if key in _MODULES:
        return _MODULES[key]
    path = kernel_dir() / f"{kind}_{tag}.py"
    _write_if_changed(path, module_text(kind, values))
    modname = f"_coordinon_kernel_{kind}_{tag}"
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(modname, None)
        raise
    _MODULES[key] = module
    return module
