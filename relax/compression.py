"""How the pressure servo compresses: the strain-rate cap between chunks (issue 13's RLP knobs).

The servo of the step kernel drives the box towards the target pressure P_t with a strain rate
capped at ε̇_max = I_max √(P_t/ρ) / d̄ (``Engine.strain_rate_cap_red``, reduced units; I_max is the inertial number
``effects.pressure.max_inertial_number``).  :class:`Compression` changes that cap, and for the
preload the servo's target, at chunk boundaries only, from the state alone, so a run stays
deterministic; its stage is part of the checkpoint, so a resumed run continues it bit for bit.

Modes (scene keys under ``[protocol]``; docs/scene-format.md, docs/relax.md "RLP protocol"):

- ``compression = "servo"`` (default): one servo at I_max all the way.  With
  ``fast_inertial_number`` > 0 the cap is that inertial number while P < ``switch_pressure`` P_t:
  fast while the grains are dilute, slow near jamming (a schedule).
- ``compression = "hold"`` (RLP only): stage ``compress`` (cap ``fast_inertial_number``, or I_max)
  until P ≥ ``hold_pressure`` P_t; stage ``hold`` (box fixed, ε̇ = 0) until the grains are static
  (the force and kinetic-energy criteria), then ``finish`` (servo at I_max to the exact target);
  or, if P falls below ``release_pressure`` P_t (the structure gave way), back to ``compress``.
- ``preload_pressure`` > 0 (RLP, with ``servo``): stage ``preload`` takes the packing to static
  equilibrium at that pressure, stage ``unload`` then brings it to P_t with the cap
  ``unload_inertial_number``; the stop criteria apply in ``unload`` only.

Measured (docs/relax.md): neither ``hold`` nor the preload gives looser static packings at 10 kPa;
they are kept as knobs so that the study's rows can be rerun.
"""

from __future__ import annotations

import math

#: Stages and the cap each one uses (attribute names of :class:`Compression`).
_STAGES = ("servo", "compress", "hold", "finish", "preload", "unload")


class Compression:
    """The servo's cap (and preload target) as a function of the state, one decision per chunk.

    Parameters
    ----------
    scene : relax.scene.Scene
    engine : relax.engine.Engine
        Its servo cap and target (``strain_rate_cap_red``, ``pressure_target_red``) are set by
        :meth:`update`, called at every chunk boundary before the chunk.
    dbar : float
        Mean diameter, length unit.
    p_tol : float
        ``stop.pressure_tol``: the preload counts as reached within it.
    """

    def __init__(self, scene, engine, dbar: float, p_tol: float):
        p = scene.params
        rlp = scene.protocol == "rlp"
        self.mode = p.get("protocol.compression", "servo") if rlp else "servo"
        self.pt = float(p["effects.pressure.target"]) / scene.material.shear_modulus if engine.servo else 0.0
        self.dbar = float(dbar)
        self.p_tol = float(p_tol)
        self.i_max = float(p.get("effects.pressure.max_inertial_number", 1e-3))
        self.i_fast = float(p.get("protocol.fast_inertial_number", 0.0)) or self.i_max
        self.switch = float(p.get("protocol.switch_pressure", 0.1))
        self.hold_at = float(p.get("protocol.hold_pressure", 0.5))
        self.release = float(p.get("protocol.release_pressure", 0.05))
        self.i_unload = float(p.get("protocol.unload_inertial_number", 1e-4))
        pre = float(p.get("protocol.preload_pressure", 0.0)) if rlp else 0.0
        self.pre = pre / scene.material.shear_modulus if pre > 0 else 0.0
        if self.pre > 0 and self.mode != "servo":
            raise ValueError("protocol.preload_pressure: needs protocol.compression = 'servo'")
        if self.pre > 0 and self.pre <= self.pt:
            raise ValueError(
                "protocol.preload_pressure: must exceed effects.pressure.target "
                "(the packing is unloaded from it to the target)"
            )
        self.stage = {"hold": "compress"}.get(self.mode, "servo")
        if self.pre > 0:
            self.stage = "preload"
        self.n_holds = 0
        self.pre_phi = math.nan
        self.pre_steps = -1
        # the plain servo (no schedule, no hold, no preload) keeps the engine's own cap: nothing to do
        self.active = bool(engine.servo) and (self.mode != "servo" or self.i_fast != self.i_max or self.pre > 0)

    # ------------------------------------------------------------ state
    def state(self) -> dict:
        """What a checkpoint must hold to continue the schedule (JSON-safe)."""
        return {"stage": self.stage, "n_holds": self.n_holds, "pre_phi": self.pre_phi, "pre_steps": self.pre_steps}

    def restore(self, state) -> None:
        """Continue from :meth:`state` of a checkpoint (``None``: a checkpoint without one,
        i.e. a plain servo run).  The engine's cap and target come from the checkpoint itself."""
        if not state:
            return
        if state.get("stage") not in _STAGES:
            raise ValueError(f"checkpoint: unknown compression stage {state.get('stage')!r}")
        self.stage = state["stage"]
        self.n_holds = int(state.get("n_holds", 0))
        self.pre_phi = float(state.get("pre_phi", math.nan))
        self.pre_steps = int(state.get("pre_steps", -1))

    def info(self, shear_modulus: float) -> dict:
        """Provenance keys of a finished run (only for the non-default modes)."""
        out = {}
        if self.mode != "servo":
            out.update(compression=self.mode, n_holds=int(self.n_holds))
        if self.pre > 0:
            out.update(
                preload_pressure=float(self.pre * shear_modulus),
                preload_phi=float(self.pre_phi),
                preload_steps=int(self.pre_steps),
            )
        return out

    # ---------------------------------------------------------- control
    def _edot(self, inertial_number: float, pressure: float) -> float:
        return inertial_number * math.sqrt(pressure) / self.dbar

    def _apply(self, engine) -> None:
        """Set the servo cap (and target) of the current stage on ``engine``."""
        stage = self.stage
        if stage == "preload":
            engine.pressure_target_red = self.pre
            slow, fast = self._edot(self.i_max, self.pre), self._edot(self.i_fast, self.pre)
            engine.strain_rate_cap_red = fast if engine.pressure_red < self.switch * self.pre else slow
        elif stage == "unload":
            engine.pressure_target_red = self.pt
            engine.strain_rate_cap_red = self._edot(self.i_unload, self.pt)
        elif stage == "servo":
            fast = engine.pressure_red < self.switch * self.pt
            engine.strain_rate_cap_red = self._edot(self.i_fast if fast else self.i_max, self.pt)
        else:  # hold mode
            engine.strain_rate_cap_red = {
                "compress": self._edot(self.i_fast, self.pt),
                "hold": 0.0,
                "finish": self._edot(self.i_max, self.pt),
            }[stage]

    def update(self, engine, static: bool) -> None:
        """One decision at a chunk boundary.

        Parameters
        ----------
        engine : relax.engine.Engine
        static : bool
            The force and kinetic-energy stop criteria hold now.
        """
        if not self.active:
            return
        P = engine.pressure_red
        if self.stage == "preload" and static and abs(P - self.pre) < self.p_tol * self.pre:
            self.stage = "unload"
            self.pre_phi, self.pre_steps = float(engine.phi), int(engine.steps)
        elif self.stage == "compress" and P >= self.hold_at * self.pt:
            self.stage = "hold"
            self.n_holds += 1
        elif self.stage == "hold" and static:
            self.stage = "finish"
        elif self.stage in ("hold", "finish") and P < self.release * self.pt:
            self.stage = "compress"
        self._apply(engine)
