"""Scene files: TOML descriptions of one relaxation (input, material, effects, protocol, stop).

Every key is listed in ``docs/scene-format.md``.  Reading a scene validates it
completely: unknown sections or keys, wrong types, wrong units, out-of-range
values (μ < 0, ...) raise :class:`SceneError` with the key, the allowed values
and the file line, before any work starts.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hardpack.validate import toml_line

from .effects import ALL_EFFECTS, NORMAL_DAMPING, declares_rolling_spring
from .material import Material
from .units import parse_quantity

PROTOCOLS = ("rcp", "rlp", "settle", "relax")


class SceneError(ValueError):
    """A scene file is invalid; the message names file, line, key and the allowed values."""


# Schema: section -> key -> (kind, default).  kind is a quantity kind of
# relax.units, or "float", "int", "str", "bool", "choice:<a|b>", "float_or_auto".
_SCHEMA: dict[str, dict[str, tuple[str, Any]]] = {
    "scene": {"name": ("str", ""), "protocol": ("choice:" + "|".join(PROTOCOLS), None)},
    "input": {"packing": ("str", None), "n": ("int", None), "phi": ("float", None), "seed": ("int", 0)},
    "material": {
        "shear_modulus": ("pressure", 29e9),
        "poisson_ratio": ("float", 0.2),
        "radius": ("length", 50e-6),
        "density": ("density", 2500.0),
    },
    "effects.hertz": {
        "damping": ("choice:" + "|".join(NORMAL_DAMPING), "restitution"),
        "restitution": ("float", 0.5),
        "gamma": ("rate", 0.0),
    },
    "effects.friction": {"mu": ("float", 0.5), "tangential_damping": ("float", 1.0)},
    "effects.rolling": {
        "mu_r": ("float", 0.01),
        "model": ("choice:constant|spring", "constant"),
        "damping": ("float", 0.0),
    },
    "effects.background_damping": {"translational": ("rate", 0.0), "rotational": ("rate", 0.0)},
    "effects.local_damping": {"alpha": ("float", 0.7)},
    "effects.pressure": {"target": ("pressure", 1e5), "max_inertial_number": ("float", 1e-3), "gain": ("float", 1.0)},
    "effects.gravity": {"g": ("acceleration", 9.81)},
    "effects.fire": {"alpha_start": ("float", 0.1), "f_alpha": ("float", 0.99), "n_min": ("int", 5)},
    "protocol": {
        "unjam_dphi": ("float", 0.005),
        "shake": ("float", 0.0),
        "skin": ("float", 0.1),
        # how the servo compresses (relax.compression; issue 13)
        "compression": ("choice:servo|hold", "servo"),
        "fast_inertial_number": ("float", 0.0),
        "switch_pressure": ("float", 0.1),
        "hold_pressure": ("float", 0.5),
        "release_pressure": ("float", 0.05),
        "preload_pressure": ("pressure", 0.0),
        "unload_inertial_number": ("float", 1e-4),
    },
    "timestep": {"fraction": ("float", 0.5)},
    "stop": {
        "force_tol": ("float", 1e-3),
        "ke_tol": ("float", 1e-8),
        "pressure_tol": ("float", 0.01),
        "max_steps": ("int", 5_000_000),
        "max_wall_time": ("time", 3600.0),
        "min_steps": ("int", 1000),
    },
    "output": {
        "rattler_min_contacts": ("int_or_auto", "auto"),
        "checkpoint_interval": ("time", 10.0),
        "progress_interval": ("time", 2.0),
    },
}

# Ranges: key -> (low, high, low_inclusive, high_inclusive, explanation)
_RANGES = {
    "material.shear_modulus": (0.0, math.inf, False, False, "a modulus in Pa, e.g. '29 GPa'"),
    "material.radius": (0.0, math.inf, False, False, "a length in m, e.g. '50 um'"),
    "material.density": (0.0, math.inf, False, False, "a density in kg/m^3, e.g. '2500 kg/m^3'"),
    "material.poisson_ratio": (-1.0, 0.5, False, False, ""),
    "effects.hertz.restitution": (0.0, 1.0, False, True, "coefficient of normal restitution"),
    "effects.hertz.gamma": (0.0, math.inf, True, False, ""),
    "effects.friction.mu": (0.0, math.inf, True, False, "μ < 0 has no meaning"),
    "effects.friction.tangential_damping": (0.0, math.inf, True, False, ""),
    "effects.rolling.mu_r": (0.0, math.inf, True, False, ""),
    "effects.rolling.damping": (0.0, 1.0, True, True, "η_r, the rolling dashpot's fraction of critical damping"),
    "effects.background_damping.translational": (0.0, math.inf, True, False, ""),
    "effects.background_damping.rotational": (0.0, math.inf, True, False, ""),
    "effects.local_damping.alpha": (0.0, 1.0, True, False, "Cundall's α must be in [0, 1)"),
    "effects.pressure.target": (0.0, math.inf, False, False, ""),
    "effects.pressure.max_inertial_number": (0.0, 1.0, False, True, ""),
    "effects.pressure.gain": (0.0, math.inf, False, False, ""),
    "effects.gravity.g": (0.0, math.inf, True, False, ""),
    "effects.fire.alpha_start": (0.0, 1.0, False, True, "FIRE's mixing a_start, in (0, 1] (Bitzek et al.: 0.1)"),
    "effects.fire.f_alpha": (0.0, 1.0, False, True, "FIRE's decay of a, in (0, 1] (Bitzek et al.: 0.99)"),
    "effects.fire.n_min": (0, 10**9, True, True, "FIRE's steps with F·v > 0 before a decays (Bitzek et al.: 5)"),
    "input.n": (2, math.inf, True, False, ""),
    "input.phi": (
        0.0,
        0.45,
        False,
        True,
        "random sequential addition reaches φ ≈ 0.38 at most; use φ ≤ 0.35 for a quick start",
    ),
    "protocol.unjam_dphi": (0.0, 0.2, True, True, ""),
    "protocol.shake": (0.0, 10.0, True, True, "rms start velocity in units of sqrt(P_target / density)"),
    "protocol.skin": (0.01, 1.0, True, True, "neighbour-list skin in mean diameters"),
    "protocol.fast_inertial_number": (
        0.0,
        1.0,
        True,
        True,
        "0 = off (effects.pressure.max_inertial_number all the way)",
    ),
    "protocol.switch_pressure": (0.0, 1.0, True, True, "fraction of the target pressure"),
    "protocol.hold_pressure": (0.0, 10.0, False, True, "fraction of the target pressure"),
    "protocol.release_pressure": (0.0, 1.0, True, False, "fraction of the target pressure"),
    "protocol.preload_pressure": (0.0, math.inf, True, False, "0 = off; else above effects.pressure.target"),
    "protocol.unload_inertial_number": (0.0, 1.0, False, True, "servo cap while unloading from the preload"),
    "timestep.fraction": (0.0, 1.0, False, True, "1 is the stability bound of the integrator"),
    "stop.force_tol": (0.0, math.inf, False, False, ""),
    "stop.ke_tol": (0.0, math.inf, False, False, ""),
    "stop.pressure_tol": (0.0, 1.0, False, False, ""),
    "stop.max_steps": (1, math.inf, True, False, ""),
    "stop.min_steps": (0, math.inf, True, False, ""),
    "stop.max_wall_time": (0.0, math.inf, False, False, ""),
    "output.checkpoint_interval": (0.0, math.inf, False, False, ""),
    "output.progress_interval": (0.0, math.inf, False, False, ""),
}


def _find_line(text: str, dotted: str) -> int | None:
    """1-based line of ``dotted`` (``section.sub.key``) in the TOML text, or None.

    :func:`hardpack.validate.toml_line`, falling back to the key's first line in any
    table (a scene error then still points near its cause).
    """
    return toml_line(text, dotted, anywhere=True)


@dataclass(frozen=True)
class Scene:
    """A validated scene.

    Attributes
    ----------
    name, protocol : str
    path : str or None
        The scene file, if read from one.
    input_packing : str or None
        Path of the input packing (absolute, resolved against the scene file).
    n, phi_init, seed : random dilute start (rlp and settle protocols).
    material : Material
    effects : frozenset of str
        Declared effects (``hertz`` always; ``friction`` only if μ > 0).
    params : dict
        Flat mapping ``"section.key" -> value`` in SI units (see docs/scene-format.md).
    """

    name: str
    protocol: str
    material: Material
    effects: frozenset
    params: dict = field(default_factory=dict)
    path: str | None = None
    input_packing: str | None = None
    n: int | None = None
    phi_init: float | None = None
    seed: int = 0

    # ----------------------------------------------------------- construction
    @classmethod
    def from_toml(cls, path) -> Scene:
        """Read and validate a scene file, given by path or by built-in name (``"rcp-line"``).

        Raises
        ------
        SceneError
            With ``file:line: key: problem; allowed: ...``.
        FileNotFoundError
            Neither a file nor a built-in scene (the message lists the built-in scenes).
        """
        from hardpack.builtin import resolve

        path = resolve("scene", path)
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise SceneError(
                f"{path}: not a scene file: byte {exc.start} is not UTF-8 text (a binary file?); "
                "a scene is a TOML text file, see docs/scene-format.md"
            ) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML: {exc}") from None
        return cls.from_dict(data, path=str(path), text=text)

    @classmethod
    def from_dict(cls, data: dict, path: str | None = None, text: str = "") -> Scene:
        """Validate a parsed scene mapping (as from :func:`tomllib.loads`)."""
        where = path or "<scene>"

        def fail(dotted, problem, allowed=None):
            line = _find_line(text, dotted) if text else None
            loc = f"{where}:{line}" if line else where
            msg = f"{loc}: {dotted}: {problem}"
            if allowed:
                msg += f"; allowed: {allowed}"
            raise SceneError(msg)

        flat: dict[str, Any] = {}
        effects = {"hertz"}
        for top, value in data.items():
            if top == "effects":
                if not isinstance(value, dict):
                    fail("effects", "must be a table of effect tables", ", ".join(ALL_EFFECTS))
                for eff, table in value.items():
                    if eff not in ALL_EFFECTS:
                        fail(f"effects.{eff}", f"unknown effect {eff!r}", ", ".join(ALL_EFFECTS))
                    if not isinstance(table, dict):
                        fail(f"effects.{eff}", "must be a table (write [effects." + eff + "])")
                    effects.add(eff)
                    flat.update(cls._section(f"effects.{eff}", table, fail))
            elif top in _SCHEMA:
                if not isinstance(value, dict):
                    fail(top, "must be a table", f"[{top}] with keys " + ", ".join(_SCHEMA[top]))
                flat.update(cls._section(top, value, fail))
            else:
                allowed = ", ".join([s for s in _SCHEMA if not s.startswith("effects.")] + ["effects"])
                fail(top, f"unknown section [{top}]", allowed)
        # defaults
        for section, keys in _SCHEMA.items():
            if section.startswith("effects.") and section.split(".")[1] not in effects:
                continue
            for key, (_, default) in keys.items():
                flat.setdefault(f"{section}.{key}", default)
        protocol = flat["scene.protocol"]
        if protocol is None:
            fail("scene.protocol", "missing", ", ".join(PROTOCOLS))
        # cross-key checks
        has_file = flat.get("input.packing") is not None
        has_random = flat.get("input.n") is not None or flat.get("input.phi") is not None
        if protocol in ("rcp", "relax") and not has_file:
            fail("input.packing", f"protocol {protocol!r} needs an input packing file", "a path to a .h5 packing")
        if has_random and (flat.get("input.n") is None or flat.get("input.phi") is None):
            fail("input.n" if flat.get("input.n") is None else "input.phi", "a random start needs both n and phi")
        if protocol in ("rlp", "settle") and not (has_file or has_random):
            fail("input.n", f"protocol {protocol!r} needs a packing file or a random start (n, phi, seed)")
        if "gravity" in effects and "pressure" in effects:
            fail(
                "effects.pressure",
                "gravity with walls and the pressure servo cannot be combined",
                "one of [effects.gravity] or [effects.pressure]",
            )
        if protocol in ("rcp", "rlp") and "pressure" not in effects:
            fail("effects.pressure", f"protocol {protocol!r} needs the pressure servo", "[effects.pressure]")
        if (
            "effects.hertz.damping" in flat
            and flat["effects.hertz.damping"] == "viscous"
            and flat["effects.hertz.gamma"] <= 0
        ):
            fail("effects.hertz.gamma", "damping = 'viscous' needs gamma > 0", "a rate such as '1e6 1/s'")
        if (
            not ({"background_damping", "local_damping"} & effects)
            and flat["effects.hertz.damping"] == "none"
            and protocol != "relax"
        ):
            fail(
                "effects.hertz.damping",
                "a relaxation with no damping at all never reaches static equilibrium",
                "restitution, tsuji, viscous, or declare [effects.background_damping]/[effects.local_damping]",
            )
        if (
            "rolling" in effects
            and flat.get("effects.rolling.damping", 0.0) > 0.0
            and flat.get("effects.rolling.model") != "spring"
        ):
            fail(
                "effects.rolling.damping",
                "damping > 0 is the rolling spring's dashpot; the constant-torque model has no rolling angle to damp",
                "model = 'spring', or damping = 0",
            )
        if "friction" in effects and flat["effects.friction.mu"] == 0.0:
            effects.discard("friction")
        _check_plausible_material(flat, data.get("material"), fail, where, text)
        material = Material(
            flat["material.shear_modulus"],
            flat["material.poisson_ratio"],
            flat["material.radius"],
            flat["material.density"],
        )
        inp = flat.get("input.packing")
        if inp is not None and path is not None:
            inp = str((Path(path).parent / inp).resolve())
        return cls(
            name=flat["scene.name"] or (Path(path).stem if path else "scene"),
            protocol=protocol,
            material=material,
            effects=frozenset(effects),
            params=flat,
            path=path,
            input_packing=inp,
            n=flat.get("input.n"),
            phi_init=flat.get("input.phi"),
            seed=int(flat.get("input.seed") or 0),
        )

    @staticmethod
    def _section(section: str, table: dict, fail) -> dict:
        schema = _SCHEMA[section]
        out = {}
        for key, value in table.items():
            dotted = f"{section}.{key}"
            if key not in schema:
                fail(dotted, f"unknown key {key!r} in [{section}]", ", ".join(schema))
            kind, _ = schema[key]
            try:
                out[dotted] = _convert(value, kind)
            except (TypeError, ValueError) as exc:
                allowed = kind[7:].replace("|", ", ") if kind.startswith("choice:") else None
                fail(dotted, str(exc), allowed)
            if dotted in _RANGES and isinstance(out[dotted], (int, float)):
                lo, hi, lo_in, hi_in, why = _RANGES[dotted]
                v = out[dotted]
                ok = (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)
                if not ok:
                    interval = f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
                    fail(dotted, f"value {v!r} is out of range" + (f" ({why})" if why else ""), interval)
        return out

    # ------------------------------------------------------------- variants
    @property
    def mu(self) -> float:
        """Friction coefficient (0 when the friction effect is absent)."""
        return float(self.params.get("effects.friction.mu", 0.0)) if "friction" in self.effects else 0.0

    def with_mu(self, mu: float) -> Scene:
        """The same scene at friction coefficient μ (μ = 0 removes the friction effect, except beside
        the rolling spring, ``effects.rolling.model = "spring"``, which keeps its rolling angle in the
        friction effect's per-contact history: there μ = 0 is a zero Coulomb cap).

        Raises
        ------
        ValueError
            If μ is negative or not finite.
        """
        mu = float(mu)
        if not math.isfinite(mu) or mu < 0:
            raise ValueError(f"mu: must be finite and >= 0, got {mu!r}")
        params = dict(self.params)
        effects = set(self.effects)
        if mu == 0.0 and not declares_rolling_spring(effects, params):
            effects.discard("friction")
            params.pop("effects.friction.mu", None)
        else:
            effects.add("friction")
            params["effects.friction.mu"] = mu
            params.setdefault("effects.friction.tangential_damping", 1.0)
        return dataclasses.replace(self, effects=frozenset(effects), params=params)

    def with_params(self, **changes) -> Scene:
        """A copy with ``params`` entries replaced; keys use ``__`` for dots (``stop__force_tol=1e-4``)."""
        params = dict(self.params)
        for k, v in changes.items():
            dotted = k.replace("__", ".")
            if dotted not in params:
                raise KeyError(f"{dotted}: not a parameter of this scene; known: {sorted(params)}")
            params[dotted] = v
        return dataclasses.replace(self, params=params)

    def with_input(self, packing_path) -> Scene:
        """The same scene starting from another packing file."""
        return dataclasses.replace(self, input_packing=str(Path(packing_path).resolve()), n=None, phi_init=None)

    def rattler_min_contacts(self, mu: float | None = None) -> int:
        """Rattler threshold: a grain with fewer force-carrying contacts is a rattler.

        ``auto`` means 4 (= d + 1) for μ = 0 and 2 for μ > 0.
        """
        v = self.params.get("output.rattler_min_contacts", "auto")
        if v == "auto":
            mu = self.mu if mu is None else mu
            return 4 if mu == 0 else 2
        return int(v)

    def __repr__(self) -> str:
        src = f"Scene.from_toml({self.path!r})" if self.path else f"Scene(name={self.name!r})"
        return f"{src}  # protocol={self.protocol}, effects={sorted(self.effects)}, mu={self.mu:g}"


# Material values of granular matter, from hydrogel beads to steel and tungsten carbide (key ->
# (low, high, SI unit, the glass-bead value written with a unit)).  A value outside is refused when it
# was given as a bare number (its unit is a guess: `shear_modulus = 29` is 29 Pa, not 29 GPa) and
# warned about when it carries a unit.
PLAUSIBLE = {
    "material.shear_modulus": (1e3, 1e12, "Pa", "'29 GPa'"),
    "material.radius": (1e-7, 1.0, "m", "'50 um'"),
    "material.density": (10.0, 3e4, "kg/m^3", "'2500 kg/m^3'"),
}


class SceneWarning(UserWarning):
    """A scene value that is legal but far outside what the scenes describe."""


def _check_plausible_material(flat: dict, raw, fail, where: str, text: str) -> None:
    import warnings

    raw = raw if isinstance(raw, dict) else {}
    for dotted, (lo, hi, unit, example) in PLAUSIBLE.items():
        v = flat.get(dotted)
        if v is None or lo <= v <= hi:
            continue
        key = dotted.split(".")[1]
        problem = f"{v:g} {unit} is far outside the range of granular materials [{lo:g}, {hi:g}] {unit}"
        if not isinstance(raw.get(key), str):  # a bare number, i.e. SI: probably a unit forgotten
            fail(dotted, problem + f" (a bare number is in {unit}); write the unit, e.g. {key} = {example}")
        line = _find_line(text, dotted) if text else None
        warnings.warn(
            f"{where}:{line}: {dotted}: {problem}; check the unit"
            if line
            else f"{where}: {dotted}: {problem}; check the unit",
            SceneWarning,
            stacklevel=4,
        )


def _convert(value, kind: str):
    if kind == "str":
        if not isinstance(value, str):
            raise TypeError(f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise TypeError(f"expected true or false, got {value!r}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"expected an integer, got {type(value).__name__} {value!r}")
        return int(value)
    if kind == "int_or_auto":
        if value == "auto":
            return "auto"
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise TypeError(f"expected 'auto' or a non-negative integer, got {value!r}")
        return int(value)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"must be finite, got {value!r}")
        return float(value)
    if kind.startswith("choice:"):
        choices = kind[7:].split("|")
        if value not in choices:
            raise ValueError(f"{value!r} is not one of the choices")
        return value
    return parse_quantity(value, kind)
