"""The kernel's parameter vector ``prm`` of an :class:`relax.engine.Engine`, from the scene's parameters.

The slots are those of :mod:`relax._kernels_step` (reduced units, :mod:`relax.units`); code
outside the kernels reads and sets them through the engine's properties.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernels_step as K
from .effects import restitution_beta, tsuji_alpha


def reference_overlap(effects, params, radii, box, estar_red) -> float:
    """A typical contact overlap δ_ref (length unit) for the time-step cap.

    With the pressure servo: the overlap of a Hertz contact carrying the mean
    force of a packing at the target pressure, F = π d² P / (Z φ) with Z = 6,
    φ = 0.64 (from P = Z φ F / (π d²), the contact virial of monodisperse
    spheres).  With gravity: the same at the pressure ρ g L_z at the floor.
    Otherwise 10⁻⁴ of a mean diameter.
    """
    d = 2.0 * float(np.mean(radii))
    p_red = None
    if "pressure" in effects:
        p_red = params["_p_target_red"]
    elif "gravity" in effects:
        p_red = max(params["_g_red"] * box[2] * 0.6, 1e-300)
    if p_red is None:
        return 1e-4 * d
    force = math.pi * d * d * p_red / (6.0 * 0.64)
    rstar = d / 4.0
    return (3.0 * force / (4.0 * estar_red * math.sqrt(rstar))) ** (2.0 / 3.0)


def parameter_vector(engine, params) -> np.ndarray:
    """``prm`` for ``engine`` (an Engine being built: its material, units, grains and flags are read).

    Parameters
    ----------
    engine : relax.engine.Engine
    params : dict
        Scene parameters in SI (``Scene.params``).

    Returns
    -------
    ndarray (K.N_PRM,) float64
        The contact law's constants, damping, servo and gravity settings, the time-step cap
        (``P_DTMAX``, from the Hertz frequency at :func:`reference_overlap` or at the largest
        overlap present at the start) and the initial time step.
    """
    mat = engine.material
    tau = engine.tau_s
    prm = np.zeros(K.N_PRM)
    estar = mat.effective_young_reduced
    prm[K.P_ESTAR] = estar
    prm[K.P_G8] = 8.0 * mat.effective_shear_reduced
    prm[K.P_MU] = engine.mu
    mode = params.get("effects.hertz.damping", "none")
    e = float(params.get("effects.hertz.restitution", 0.5))
    if mode == "viscous":
        prm[K.P_DAMP] = float(params["effects.hertz.gamma"]) * tau
    elif mode == "restitution":
        prm[K.P_DAMP] = -2.0 * math.sqrt(5.0 / 6.0) * restitution_beta(e)
    elif mode == "tsuji":
        # Tsuji et al. (1992): η = α(e) √(m* k) δ^{1/4} with F_n = k δ^{3/2}, i.e.
        # α √(m* F_n/δ) = α √(m* (2/3) k_n) in terms of the kernel's k_n = dF_n/dδ
        # (the convention of LAMMPS' `damping tsuji`; tests/relax_tests/test_relax_lammps.py)
        prm[K.P_DAMP] = tsuji_alpha(e) * math.sqrt(2.0 / 3.0)
    prm[K.P_XT] = float(params.get("effects.friction.tangential_damping", 1.0))
    prm[K.P_MUR] = float(params.get("effects.rolling.mu_r", 0.0))
    prm[K.P_ETAR] = float(params.get("effects.rolling.damping", 0.0)) if engine.rspr == 2 else 0.0
    prm[K.P_GBG] = float(params.get("effects.background_damping.translational", 0.0)) * tau
    prm[K.P_GROT] = float(params.get("effects.background_damping.rotational", 0.0)) * tau
    prm[K.P_ALPHA] = float(params.get("effects.local_damping.alpha", 0.0))
    if "fire" in engine.effects:
        prm[K.P_FIRE_A0] = float(params.get("effects.fire.alpha_start", 0.1))
        prm[K.P_FIRE_FA] = float(params.get("effects.fire.f_alpha", 0.99))
        prm[K.P_FIRE_NMIN] = float(params.get("effects.fire.n_min", 5))
        prm[K.P_FIRE_A] = prm[K.P_FIRE_A0]
        prm[K.P_FIRE_NPOS] = 0.0
    d = 2.0 * float(engine.R.mean())
    local = dict(params)
    if engine.servo:
        p_red = float(params["effects.pressure.target"]) / mat.shear_modulus
        prm[K.P_PT] = p_red
        prm[K.P_EDOT] = float(params["effects.pressure.max_inertial_number"]) * math.sqrt(p_red) / d
        prm[K.P_GAIN] = float(params.get("effects.pressure.gain", 1.0))
        local["_p_target_red"] = p_red
    if engine.grav:
        g_red = float(params["effects.gravity.g"]) * tau * tau / engine.length_scale_m
        prm[K.P_G] = g_red
        local["_g_red"] = g_red
    frac = float(params.get("timestep.fraction", 0.5))
    prm[K.P_FRAC] = frac
    dref = reference_overlap(engine.effects, local, engine.R, engine.box, estar)
    # also cover the overlaps present at the start
    from hardpack.neighbors import near_pairs

    i, j, gap, _ = (
        near_pairs(np.mod(engine.x, engine.box), engine.R, engine.box, 0.0, relative=False)
        if not engine.grav
        else (None, None, np.zeros(0), None)
    )
    if gap.size:
        dref = max(dref, float(-gap.min()))
    rstar = float(engine.R.mean()) / 2.0
    kn = 2.0 * estar * math.sqrt(rstar * dref) * (1.0 + (3.5 * prm[K.P_G8] / (2.0 * estar) if engine.fric else 0.0))
    om2 = 12.0 * kn / float(engine.mass.min())
    prm[K.P_DTMAX] = frac * 2.0 / math.sqrt(om2)
    prm[K.P_DT] = prm[K.P_DTMAX]
    prm[K.P_SKIN] = engine.skin
    prm[K.P_WEPS] = 1e-12
    return prm
