"""The sweep file: a TOML description of a μ-sweep, parsed and validated (:class:`SweepConfig`).

A sweep is the cross product N × seed × protocol × μ (expanded into runs by
:func:`compare.sweep.plan.expand_runs`).  Every key of the file is documented in
``docs/sweeps.md``.

Validation happens here, before any work: an unknown key, a wrong type or a
value out of range raises :class:`SweepFileError`, whose message names the key,
the allowed values and the line of the file.

Friction μ = ∞ is written ``"inf"`` in the file.  The relaxer integrates a
finite Coulomb cap, so ∞ is mapped to the finite value ``mu_inf`` (default
1e6, i.e. a cap 10^6 × F_n that no contact reaches in a static packing); run
ids and the index keep the label ``inf`` and record the finite value used.
"""

from __future__ import annotations

import importlib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from hardpack.validate import toml_line

from .model import SweepConfig, mu_label  # noqa: F401  (the config's value type, re-exported)

PROTOCOLS = ("rcp", "rlp")
KINDS = ("ls", "rcp", "rlp")
DEFAULT_RUNNER = "compare.sweep:pipeline_runner"
DEFAULT_MU_INF = 1e6

# table -> {key: (expected type description, default)}
_SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "sweep": {
        "name": ("string", None),
        "output": ("string (folder)", None),
        "n": ("integer >= 2 or list of them", None),
        "seeds": ("integer >= 0 or list of them", None),
        "mu": ('list of numbers >= 0 or "inf"', None),
        "mu_inf": ("finite number > 0", DEFAULT_MU_INF),
        "protocols": (f"list of {list(PROTOCOLS)}", list(PROTOCOLS)),
        "runner": ('string "package.module:function"', DEFAULT_RUNNER),
        "allow_unconverged": ("boolean", False),
    },
    # free keyword arguments of hardpack.generate (checked against its signature), or ``packing`` alone
    "generator": {},
    "relax": {
        "rcp_scene": ("string (path, relative to the sweep file)", None),
        "rlp_scene": ("string (path, relative to the sweep file)", None),
        "options": ("table of keyword arguments of relax.run", {}),
    },
    "analysis": {
        "enabled": ("boolean", True),
        "options": ("table of keyword arguments of compare.analyze", {}),
        "report": ("boolean", True),
    },
    "dask": {
        "workers": ('integer >= 1 or "auto"', "auto"),
        "cores_per_worker": ("integer >= 1", 1),
        "threads_per_worker": ("integer >= 1", 1),
        "retries": ("integer >= 0", 1),
        "allowed_failures": ("integer >= 0", 3),
        "scheduler": ('string "tcp://host:port" or ""', ""),
        "memory_limit": ('string like "4GiB" or "auto"', "auto"),
        "order": ('string "plan" or "longest"', "plan"),
        "costs": ('string (an earlier sweep\'s index or folder, relative to the sweep file) or ""', ""),
    },
}
_REQUIRED = {("sweep", "n"), ("sweep", "seeds"), ("sweep", "mu")}


class SweepFileError(ValueError):
    """A sweep file is malformed; the message names the key, the allowed values and the line."""


# ----------------------------------------------------------------- locating keys
def _line_of(text: str, table: str, key: str | None = None) -> int | None:
    """1-based line of ``key`` inside ``[table]`` (or of the table header), None if not found.

    :func:`hardpack.validate.toml_line`; a key in another table does not count.
    """
    return toml_line(text, table if key is None else f"{table}.{key}")


def _err(path, text, table, key, message) -> SweepFileError:
    line = _line_of(text, table, key) if text is not None else None
    where = f"{path}" + (f", line {line}" if line else "")
    name = f"[{table}] {key}" if key else f"[{table}]"
    return SweepFileError(f"{where}: {name}: {message}")


def _int_list(value, path, text, key, minimum):
    values = value if isinstance(value, list) else [value]
    if not values:
        raise _err(path, text, "sweep", key, "must not be empty")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise _err(path, text, "sweep", key, f"expected {_SCHEMA['sweep'][key][0]}, got {v!r}")
    if len(set(values)) != len(values):
        raise _err(path, text, "sweep", key, f"duplicate values in {values}")
    return tuple(values)


def _mu_list(value, path, text):
    values = value if isinstance(value, list) else [value]
    if not values:
        raise _err(path, text, "sweep", "mu", "must not be empty")
    out = []
    for v in values:
        if isinstance(v, str) and v.strip().lower() in ("inf", "infinity"):
            out.append(math.inf)
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise _err(path, text, "sweep", "mu", f'expected numbers >= 0 or "inf" (for μ = ∞), got {v!r}')
        out.append(float(v))
    labels = [mu_label(m) for m in out]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise _err(path, text, "sweep", "mu", f"values {dup} appear twice (μ is labelled with 6 significant digits)")
    return tuple(out)


def _check_type(path, text, table, key, value):
    kind = _SCHEMA[table][key][0]
    if kind.endswith('or "auto"') and value == "auto":
        return
    ok = True
    if kind.startswith("string"):
        ok = isinstance(value, str)
    elif kind == "boolean":
        ok = isinstance(value, bool)
    elif kind.startswith("integer"):
        lo = 1 if ">= 1" in kind else 0
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= lo
    elif kind.startswith("table"):
        ok = isinstance(value, dict)
    elif kind.startswith("finite number"):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise _err(path, text, table, key, f"expected {kind}, got {value!r}")


def _check_signature(path, text, table, key, options: dict, target: str, fixed: tuple = ()):
    """Reject keyword arguments that ``target`` ("module:function") does not accept."""
    import inspect

    fn = _import_target(target)
    if fn is None:
        return
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    allowed = sorted(
        k
        for k, p in params.items()
        if p.kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD) and k not in fixed
    )
    for k in options:
        if k in fixed or k not in allowed:
            shown = k if key is None else f"{key}.{k}"
            raise _err(
                path,
                text,
                table,
                k if key is None else key,
                f"{shown!r} is not an argument of {target.replace(':', '.')}"
                + (" that a sweep may set (the sweep sets it per run)" if k in fixed else "")
                + f"; allowed: {[a for a in allowed if a not in fixed]}",
            )


def _check_scene(path: Path, protocol: str) -> str | None:
    """Read a scene with relax.Scene.from_toml; a problem as text, None if fine or relax is missing."""
    try:
        from relax import Scene
    except ImportError:
        return None
    try:
        scene = Scene.from_toml(path)
    except (ValueError, TypeError, OSError) as exc:
        return f"the scene is invalid: {exc}"
    if scene.protocol != protocol:
        return f"scene {str(path)!r} has protocol {scene.protocol!r}, expected {protocol!r}"
    if protocol == "rlp" and scene.phi_init is None:
        return (
            f"scene {str(path)!r} needs a random start (input.phi, the initial packing fraction); "
            "the sweep sets input.n and input.seed"
        )
    return None


def _import_target(target: str):
    """Import ``"module:function"``; None if the module is not importable (yet)."""
    module, _, attr = target.partition(":")
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return None
    return getattr(mod, attr, None)


def resolve_runner(spec: str):
    """Import a runner ``"package.module:function"`` and return the callable.

    Raises
    ------
    SweepFileError
        If the string is malformed, the module cannot be imported or the function is missing.
    """
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise SweepFileError(f'[sweep] runner: expected "package.module:function", got {spec!r}')
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise SweepFileError(f"[sweep] runner: cannot import module {module!r} ({exc})") from None
    fn = getattr(mod, attr, None)
    if not callable(fn):
        raise SweepFileError(f"[sweep] runner: module {module!r} has no function {attr!r}")
    return fn


def _packing_file(path, text, base: Path, generator: dict, n: tuple, seeds: tuple) -> Path:
    """Validate ``[generator] packing`` and return the file, resolved relative to the sweep file.

    The file replaces the generation of the one LS packing of the sweep, so the
    sweep must have exactly one N and one seed, and no other generator keys.
    """
    value = generator["packing"]
    if not isinstance(value, str) or not value:
        raise _err(
            path,
            text,
            "generator",
            "packing",
            f"expected a string (path of a packing file, relative to the sweep file), got {value!r}",
        )
    others = sorted(k for k in generator if k != "packing")
    if others:
        raise _err(
            path,
            text,
            "generator",
            "packing",
            f"cannot be combined with other [generator] keys {others}: the file is used as it is, "
            "nothing is generated; remove those keys, or remove packing to generate the LS packing",
        )
    if len(n) != 1 or len(seeds) != 1:
        raise _err(
            path,
            text,
            "generator",
            "packing",
            f"one file is one LS packing, but the sweep has n = {list(n)} and seeds = {list(seeds)}; "
            "use a single N and a single seed (those of the file) with packing, or remove packing "
            "to generate one LS packing per (N, seed)",
        )
    resolved = (base / value).resolve()
    if not resolved.is_file():
        raise _err(
            path,
            text,
            "generator",
            "packing",
            f"packing file {str(resolved)!r} does not exist (the path {value!r} is relative to "
            "the sweep file); make it with `coordinon generate`, or fix the path",
        )
    # read it now: a damaged file must stop the sweep before any run, not fail the runs that need it
    import hardpack
    from hardpack.neighbors import check_overlaps

    try:
        packing = hardpack.read(resolved)
        check_overlaps(packing.positions, packing.radii, packing.box, what=str(resolved))
    except (ValueError, TypeError, OSError, KeyError) as exc:
        why = str(exc) if str(resolved) in str(exc) else f"{str(resolved)!r}: {exc}"
        raise _err(path, text, "generator", "packing", f"the packing file cannot be used: {why}") from None
    if packing.n != n[0]:
        raise _err(
            path,
            text,
            "generator",
            "packing",
            f"packing file {str(resolved)!r} holds N = {packing.n} spheres but the sweep has n = {n[0]}; "
            f"set [sweep] n = {packing.n}, or give the packing of N = {n[0]}",
        )
    return resolved


def _check_tables(data: dict, label: str, text: str) -> None:
    """Unknown tables and keys, tables that are not tables, missing required keys."""
    for table, body in data.items():
        if table not in _SCHEMA:
            raise _err(label, text, table, None, f"unknown table; allowed tables: {list(_SCHEMA)}")
        if not isinstance(body, dict):
            raise _err(label, text, table, None, "must be a table ([" + table + "])")
        if table == "generator":
            continue
        for key in body:
            if key not in _SCHEMA[table]:
                raise _err(label, text, table, key, f"unknown key; allowed keys: {list(_SCHEMA[table])}")
    for table, key in sorted(_REQUIRED):
        if key not in data.get(table, {}):
            raise SweepFileError(
                f"{label}: [{table}] {key}: required key is missing (expected {_SCHEMA[table][key][0]})"
            )


def _scene_paths(label, text, base: Path, get, protocols, runner: str, check_targets: bool) -> dict:
    """``[relax] <protocol>_scene`` (read with ``get(table, key)``) resolved relative to the sweep file
    and checked; protocol -> Path or None."""
    scenes = {}
    for proto in PROTOCOLS:
        key = f"{proto}_scene"
        value = get("relax", key)
        if proto in protocols and value is None and runner == DEFAULT_RUNNER:
            raise _err(
                label,
                text,
                "relax",
                key,
                f"protocol {proto!r} is in [sweep] protocols but no scene is given; "
                f'add {key} = "scenes/{proto}-line.toml" (relative to the sweep file)',
            )
        if value is not None:
            scene = (base / value).resolve()
            if check_targets and proto in protocols and not scene.is_file():
                raise _err(label, text, "relax", key, f"scene file {str(scene)!r} does not exist")
            scenes[proto] = scene
        else:
            scenes[proto] = None

    if check_targets and runner == DEFAULT_RUNNER:
        for proto in protocols:
            problem = _check_scene(scenes[proto], proto)
            if problem:
                raise _err(label, text, "relax", f"{proto}_scene", problem)
    return scenes


def parse_sweep(text: str, path: str | Path | None = None, *, check_targets: bool = True) -> SweepConfig:
    """Parse and validate the text of a sweep file.

    Parameters
    ----------
    text : str
        TOML text.
    path : str or Path, optional
        The file the text came from: named in error messages; scene paths and
        ``[generator] packing`` are resolved relative to its folder (to the
        current directory without it).
    check_targets : bool
        Also check that the scene files exist and that ``[generator]``,
        ``[relax] options`` and ``[analysis] options`` name real arguments of
        ``hardpack.generate``, ``relax.driver.run`` (which ``relax.run`` calls)
        and ``compare.analyze`` (imports them).
        The file of ``[generator] packing`` is checked in any case: it is read
        (a truncated file, NaN coordinates, overlaps beyond
        ``hardpack.neighbors.MAX_INPUT_OVERLAP``) and its N must be the sweep's N.

    Returns
    -------
    SweepConfig

    Raises
    ------
    SweepFileError
        Naming the key, the allowed values and the line.
    """
    label = str(path) if path is not None else "<sweep>"
    base = Path(path).resolve().parent if path is not None else Path.cwd()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepFileError(f"{label}: not valid TOML: {exc}") from None

    _check_tables(data, label, text)

    def get(table, key):
        body = data.get(table, {})
        if key in body:
            value = body[key]
            if table != "sweep" or key not in ("n", "seeds", "mu", "protocols"):
                _check_type(label, text, table, key, value)
            return value
        default = _SCHEMA[table][key][1]
        return dict(default) if isinstance(default, dict) else default

    s = data["sweep"]
    n = _int_list(s["n"], label, text, "n", 2)
    seeds = _int_list(s["seeds"], label, text, "seeds", 0)
    mu = _mu_list(s["mu"], label, text)
    protocols = get("sweep", "protocols")
    if isinstance(protocols, str):
        protocols = [protocols]
    if (
        not isinstance(protocols, list)
        or not protocols
        or any(p not in PROTOCOLS for p in protocols)
        or len(set(protocols)) != len(protocols)
    ):
        raise _err(
            label,
            text,
            "sweep",
            "protocols",
            f"expected a non-empty list of distinct values from {list(PROTOCOLS)}, got {protocols!r}",
        )
    name = get("sweep", "name") or (Path(path).stem if path is not None else "sweep")
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        raise _err(label, text, "sweep", "name", f"use letters, digits, '_', '-', '.' only, got {name!r}")
    output = get("sweep", "output")
    output = Path(output) if output else Path("runs") / name
    runner = get("sweep", "runner")
    if check_targets:
        try:
            resolve_runner(runner)
        except SweepFileError as exc:
            raise _err(label, text, "sweep", "runner", str(exc).split(": ", 1)[1]) from None

    scenes = _scene_paths(label, text, base, get, protocols, runner, check_targets)

    generator = dict(data.get("generator", {}))
    packing = None
    if "packing" in generator:
        packing = _packing_file(label, text, base, generator, n, seeds)
        generator = {}
    relax_options = get("relax", "options")
    analysis_options = get("analysis", "options")
    if check_targets and runner == DEFAULT_RUNNER:
        _check_signature(
            label, text, "generator", None, generator, "hardpack.generator:generate", fixed=("n", "seed", "progress")
        )
        # relax.run forwards **kwargs to relax.driver.run: check against the function that takes them
        _check_signature(
            label,
            text,
            "relax",
            "options",
            relax_options,
            "relax.driver:run",
            fixed=("scene", "packing", "mu", "progress"),
        )
        _check_signature(label, text, "analysis", "options", analysis_options, "compare:analyze")

    dask_cfg = {k: get("dask", k) for k in _SCHEMA["dask"]}
    sched = dask_cfg["scheduler"]
    if sched and not re.match(r"^[a-z+]+://", sched):
        raise _err(label, text, "dask", "scheduler", f'expected an address like "tcp://host:8786", got {sched!r}')
    if dask_cfg["order"] not in ("plan", "longest"):
        raise _err(
            label,
            text,
            "dask",
            "order",
            f'expected "plan" (the plan\'s order) or "longest" (longest path first, with [dask] costs), '
            f"got {dask_cfg['order']!r}",
        )
    if dask_cfg["costs"]:
        dask_cfg["costs"] = str((base / dask_cfg["costs"]).resolve())
        if check_targets and not Path(dask_cfg["costs"]).exists():
            raise _err(
                label,
                text,
                "dask",
                "costs",
                f"{dask_cfg['costs']!r} does not exist; give an earlier sweep's output folder or index.jsonl",
            )
    elif dask_cfg["order"] == "longest":
        raise _err(
            label,
            text,
            "dask",
            "order",
            '"longest" needs the runs\' expected wall times: add [dask] costs = "<an earlier index.jsonl>"',
        )

    return SweepConfig(
        path=Path(path).resolve() if path is not None else None,
        name=name,
        output=output,
        n=n,
        seeds=seeds,
        mu=mu,
        mu_inf=float(get("sweep", "mu_inf")),
        protocols=tuple(protocols),
        runner=runner,
        allow_unconverged=get("sweep", "allow_unconverged"),
        generator=generator,
        rcp_scene=scenes["rcp"],
        rlp_scene=scenes["rlp"],
        relax_options=relax_options,
        analysis=get("analysis", "enabled"),
        analysis_options=analysis_options,
        report=get("analysis", "report"),
        dask=dask_cfg,
        packing=packing,
    )


def load_sweep(path, *, check_targets: bool = True) -> SweepConfig:
    """Read and validate a sweep file, given by path or built-in name (``"smoke"``; see
    :func:`parse_sweep`)."""
    from hardpack.builtin import resolve

    path = resolve("sweep", path)
    return parse_sweep(path.read_text(), path, check_targets=check_targets)
