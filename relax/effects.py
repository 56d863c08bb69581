"""The effects a scene may declare, and their parameters.

A scene starts with no effects except Hertz normal contact; each declared
effect adds its force or torque (HOOMD-style ``forces=[...]``).  The set of
declared effects selects a compiled kernel (:mod:`relax._kernels_step`), so an
absent effect costs nothing: no per-contact branch, no storage.

Effects
-------
hertz
    Hertz normal force F_n = (4/3) E* √R* δ^{3/2} with normal damping
    ``none`` | ``viscous`` (η = γ_n m*) | ``restitution`` (η = -2√(5/6) β √(m* k_n),
    β = ln e / √(ln² e + π²)) | ``tsuji`` (η = α(e) √(m* F_n/δ) = α √((2/3) m* k_n),
    Tsuji et al. 1992, as LAMMPS ``damping tsuji``).
    Always present.
friction
    Mindlin tangential spring k_t = 8 G* √(R* δ) with per-contact displacement
    history and the Coulomb cap |F_t| ≤ μ F_n; grains rotate.  Dropped when μ = 0.
rolling
    Rolling resistance |M_r| ≤ μ_r R* F_n (grains rotate): ``model = "constant"``, the full
    torque against the relative spin; or ``model = "spring"``, an elastic–plastic spring on
    the per-contact rolling angle (Ai et al. 2011), which can hold a static moment, with
    ``damping = η_r > 0`` its viscous dashpot (Ai et al.'s type C; none by default, and then
    no dashpot code in the kernel).
background_damping
    Viscous drag on every grain: F = -γ m v, M = -γ_r I ω.
local_damping
    Cundall's local non-viscous damping: F_a -= α |F_a| sign(v_a) per component.
pressure
    Isotropic servo on the box strain rate toward a target pressure.
fire
    FIRE relaxation (Bitzek et al. 2006): before every kick the velocities are turned toward
    the forces, v ← (1 − a) v + a |v| F̂, and zeroed when the power F·v turns negative.
    Not a physical force: a device for reaching static equilibrium in fewer steps where the
    slow part is an elastic mode (frictionless relaxation at N = 2000); with friction it changes
    what a protocol produces, and no shipped scene declares it (docs/rlp-protocol.md, section 5).
gravity
    Uniform gravity -g ẑ with flat Hertz walls at z = 0 and z = L_z (z is then not
    periodic); with friction the wall contacts have Mindlin springs and the Coulomb cap.
"""

from __future__ import annotations

ALL_EFFECTS = ("hertz", "friction", "rolling", "background_damping", "local_damping", "pressure", "gravity", "fire")

NORMAL_DAMPING = {"none": 0, "viscous": 1, "restitution": 2, "tsuji": 3}


def rotates(effects: frozenset) -> bool:
    """Whether grains carry angular velocity (friction or rolling resistance present)."""
    return "friction" in effects or "rolling" in effects


def declares_rolling_spring(effects, params: dict) -> bool:
    """Whether ``effects``/``params`` declare the elastic–plastic rolling spring (no checks)."""
    return "rolling" in effects and params.get("effects.rolling.model", "constant") == "spring"


def rolling_spring(effects: frozenset, params: dict) -> bool:
    """Whether the rolling resistance is the elastic–plastic spring (``effects.rolling.model``).

    Raises
    ------
    ValueError
        For the spring without the friction effect (its angle is kept in the friction history);
        the message names the fix.
    """
    spring = declares_rolling_spring(effects, params)
    if spring and "friction" not in effects:
        raise ValueError(
            "effects.rolling.model = 'spring' needs an [effects.friction] table (the rolling angle "
            "is kept beside the Mindlin displacement); add one (mu = 0 is allowed) or use model = 'constant'"
        )
    return spring


def rolling_dashpot(effects: frozenset, params: dict) -> bool:
    """Whether the rolling spring has its dashpot (``effects.rolling.damping`` η_r > 0).

    Raises
    ------
    ValueError
        For a dashpot without the spring model (the constant torque has no rolling angle to
        damp); the message names the fix.
    """
    if "rolling" not in effects or float(params.get("effects.rolling.damping", 0.0)) == 0.0:
        return False
    if not declares_rolling_spring(effects, params):
        raise ValueError(
            "effects.rolling.damping > 0 is the rolling spring's dashpot: set effects.rolling.model = "
            "'spring', or damping = 0 with the constant-torque model"
        )
    return True


def tsuji_alpha(e: float) -> float:
    """Tsuji's damping prefactor α(e) for Hertz contacts (polynomial fit used by LAMMPS ``tsuji``)."""
    return 1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4 - 18.022 * e**5 + 4.8218 * e**6


def restitution_beta(e: float) -> float:
    """β = ln e / √(ln² e + π²) (≤ 0); the restitution damping prefactor is -2√(5/6) β."""
    import math

    if e >= 1.0:
        return 0.0
    if e <= 0.0:
        return -1.0
    le = math.log(e)
    return le / math.sqrt(le * le + math.pi**2)
