"""RLP protocol study (issue 13, items 1-3): where the steps go, the knobs, the default.

Each run is scenes/rlp-line.toml (random sequential addition start at input.phi, N grains,
input.seed) with scene parameters overridden; the driver's per-chunk trace splits the run into

- dilute:   until the contacts per grain (overlapping pairs, 2 N_c / N) first reach 3;
- approach: from there until P first reaches (1 - stop.pressure_tol) P_target;
- creep:    the rest, until the stop criterion (static equilibrium at the target pressure).

Optionally (``decompress``) the relaxed packing is then taken down in pressure by decades
(10 kPa -> 1 kPa -> 100 Pa -> 10 Pa) in the same engine (tangential history kept), each
stage run to static equilibrium: φ(P), Z(P) -> φ_c, Z_c (P -> 0).

    NUMBA_CACHE_DIR=/tmp/numba-rlp PYTHONPATH=. nice -n 15 python benchmarks/bench_rlp_protocol.py \
        --set baseline --jobs 2
    ... --only NAME[,NAME]     # rerun single rows
    ... --list                  # the run names of every set

Results are merged into benchmarks/results/rlp_protocol.json (one record per run name;
a name already there is skipped unless --force).  Runs are deterministic: fixed chunk length,
and no wall-clock stop (records made before 2026-12-25 ran under the scene's 1 h limit; one
reached it, see its ``stop_reason``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "results" / "rlp_protocol.json"
SCENE = ROOT / "scenes" / "rlp-line.toml"
MU_INF = 1e6

# the protocol before issue 13, whatever the shipped scene says now
OLD = {
    "protocol.compression": "servo",
    "protocol.fast_inertial_number": 0.0,
    "effects.pressure.max_inertial_number": 1e-3,
    "effects.pressure.target": 1e4,
    "effects.local_damping.alpha": 0.7,
}


def _mu_tag(mu):
    return "inf" if mu >= MU_INF else f"{mu:g}"


def _runs():
    """name -> (set, mu, n, seed, overrides, options)"""
    R = {}

    def add(setname, name, mu, n, seed, over, **opt):
        R[f"{name}_mu{_mu_tag(mu)}_n{n}_s{seed}"] = (setname, mu, n, seed, dict(over), opt)

    # item 1: where the steps go (old protocol)
    for mu in (0.1, 1.0, MU_INF):
        add("baseline", "old", mu, 1000, 1, OLD)
    # item 2: knobs, screened at N = 1000, mu = 1 (and inf), seed 1
    for I in (1e-1, 1e-2, 1e-4):
        add("rate", f"old_I{I:g}", 1.0, 1000, 1, {**OLD, "effects.pressure.max_inertial_number": I})
    for I in (1e-1, 1e-2):
        add("rate", f"sched_I{I:g}", 1.0, 1000, 1, {**OLD, "protocol.fast_inertial_number": I})
    for I in (1e-1, 1e-2):
        for mu in (0.1, MU_INF):
            add("rate", f"old_I{I:g}", mu, 1000, 1, {**OLD, "effects.pressure.max_inertial_number": I})
    add("n10k", "old_I0.1", 0.1, 10000, 1, {**OLD, "effects.pressure.max_inertial_number": 1e-1})
    add("rate", "old", MU_INF, 1000, 2, OLD)
    add("rate", "old_I0.01", MU_INF, 1000, 2, {**OLD, "effects.pressure.max_inertial_number": 1e-2})
    for pt in (1e2, 1e3):
        add("pressure", f"old_P{pt:g}", 1.0, 1000, 1, {**OLD, "effects.pressure.target": pt})
    for a in (0.3, 0.9):
        add("damping", f"old_alpha{a:g}", 1.0, 1000, 1, {**OLD, "effects.local_damping.alpha": a})
    # (random sequential addition places 1000 grains up to φ ≈ 0.35, not 0.38)
    for phi0 in (0.15, 0.35):
        add("start", f"old_phi{phi0:g}", 1.0, 1000, 1, {**OLD, "input.phi": phi0})
    for seed in (2, 3):
        add("start", "old_phi0.15", 1.0, 1000, seed, {**OLD, "input.phi": 0.15})
    add("stop", "old_ftol1e-2", 1.0, 1000, 1, {**OLD, "stop.force_tol": 1e-2})
    # compress-and-hold
    for I in (1e-1, 1e-2, 1e-3):
        for mu in (1.0, MU_INF):
            add(
                "hold",
                f"hold_I{I:g}",
                mu,
                1000,
                1,
                {**OLD, "protocol.compression": "hold", "protocol.fast_inertial_number": I},
            )
    # damping screen: servo with the dilute schedule (I = 1e-2 until P = 0.1 P_t, then 1e-3)
    SCH = {**OLD, "protocol.fast_inertial_number": 1e-2, "stop.max_steps": 300_000}
    BG = "effects.background_damping."
    for g in (1e5, 1e6):
        for mu in (1.0, MU_INF):
            add("damp", f"sched_bg{g:g}", mu, 1000, 1, {**SCH, BG + "translational": g, BG + "rotational": g})
            add(
                "damp",
                f"hold_I0.01_bg{g:g}",
                mu,
                1000,
                1,
                {**SCH, "protocol.compression": "hold", BG + "translational": g, BG + "rotational": g},
            )
    add("damp", "sched_alpha0.9", 1.0, 1000, 1, {**SCH, "effects.local_damping.alpha": 0.9})

    # the two loosest runs of table 2, stopped at their caps while still creeping, run to the end:
    # are they static below the experiments' 0.556, and at what cost? (2026-12-22)
    def viscous(g, base=SCH):
        return {**base, BG + "translational": g, BG + "rotational": g, "stop.max_steps": 10_000_000}

    add("to_the_end", "sched_bg100000_long", 1.0, 1000, 1, viscous(1e5))

    # background damping to the end was static at 0.5587 (seed 1): a viscous fluid around the grains
    # (F = -gamma m v; 1e5 /s is Stokes drag in a 0.14 Pa s liquid for these 50 um glass beads).
    # Seeds, mu = inf, a 10x stronger drag, and the default servo instead of the schedule (2026-12-22)
    for seed in (2, 3):
        add("viscous", "sched_bg100000_long", 1.0, 1000, seed, viscous(1e5))
    for seed in (1, 2, 3):
        add("viscous", "sched_bg100000_long", MU_INF, 1000, seed, viscous(1e5))
    add("viscous", "sched_bg1000000_long", 1.0, 1000, 1, viscous(1e6))
    # N = 2000, where the default's three seeds agree to 0.0001 at mu = 1 (section 4)
    for mu in (1.0, MU_INF):
        for seed in (1, 2, 3):
            add("viscous_n2000", "sched_bg100000_long", mu, 2000, seed, viscous(1e5))
    # the default servo (I = 1e-2 throughout) in the same fluid: seed 1 at N = 1000 gave 0.5581 in 763 400 steps
    FAST = {**OLD, "effects.pressure.max_inertial_number": 1e-2}  # the default servo (scenes/rlp-line.toml)
    for seed in (1, 2, 3):
        add("viscous_fast_n2000", "fast_bg100000_long", 1.0, 2000, seed, viscous(1e5, FAST))
    add("viscous", "fast_bg100000_long", 1.0, 1000, 1, viscous(1e5, FAST))
    # it was 0.005 looser than the default at N = 2000, mu = 1 (two seeds): mu = inf, and a 3x stronger drag
    for seed in (1, 2, 3):  # seed 3 added 2026-12-25
        add("viscous_fast_n2000_more", "fast_bg100000_long", MU_INF, 2000, seed, viscous(1e5, FAST))
    add("viscous_fast_n2000_more", "fast_bg300000_long", 1.0, 2000, 1, viscous(3e5, FAST))
    # a weaker drag (3e4 /s: a 0.04 Pa s liquid), and Stokes' rotational drag with the 1e5 /s one:
    # T = -8 pi eta a^3 omega against F = -6 pi eta a v, i.e. gamma_r = 10/3 gamma for a solid sphere
    # (I = 2/5 m a^2); the rows above damp the spins at gamma (2026-12-22)
    for seed in (1, 2, 3):
        add("viscous_fast_n2000_weak", "fast_bg30000_long", 1.0, 2000, seed, viscous(3e4, FAST))
        stokes = {**viscous(1e5, FAST), BG + "rotational": 1e5 * 10 / 3}
        add("viscous_fast_n2000_stokes", "fast_bg100000_stokes_long", 1.0, 2000, seed, stokes)
    # the fluid at the paper's N: at N = 2000, mu = 1 it was 0.0045 looser than the dry default
    # (three seeds, 1.44x the steps); does that survive at N = 10^4, where the dry default is 0.5731?
    # (2026-12-25)
    add("viscous_n10k", "fast_bg100000_long", 1.0, 10000, 1, viscous(1e5, FAST))
    # fast servo throughout, lower target pressures
    for I in (1e-2, 3e-2):
        for pt in (1e3, 1e2):
            add(
                "fastP",
                f"old_I{I:g}_P{pt:g}",
                1.0,
                1000,
                1,
                {**OLD, "effects.pressure.max_inertial_number": I, "effects.pressure.target": pt},
            )
    # around the fast servo (I = 1e-2 throughout): damping, pressure
    F = {**OLD, "effects.pressure.max_inertial_number": 1e-2, "stop.max_steps": 600_000}
    for a in (0.0, 0.3, 0.9):
        for mu in (1.0, MU_INF):
            add("fastknobs", f"fast_alpha{a:g}", mu, 1000, 1, {**F, "effects.local_damping.alpha": a})
    for pt in (1e5, 1e6):
        add("fastknobs", f"fast_P{pt:g}", 1.0, 1000, 1, {**F, "effects.pressure.target": pt})
    add(
        "to_the_end",
        "fast_alpha0.9_long",
        1.0,
        1000,
        1,
        {**F, "effects.local_damping.alpha": 0.9, "stop.max_steps": 10_000_000},
    )
    for mu in (0.1, 1.0, MU_INF):
        add("decomp", "fast", mu, 1000, 1, {**F, "stop.max_steps": 5_000_000}, decompress=True)
    # a dilute start under the default servo (issue 13: the starting φ, 2026-12-17)
    for phi0 in (0.15, 0.05):
        for mu in (1.0, MU_INF):
            for seed in (1, 2, 3):
                over = {**F, "input.phi": phi0, "stop.max_steps": 3_000_000}
                add("dilute", f"fast_phi{phi0:g}", mu, 1000, seed, over)
    for mu in (0.1, 1.0, MU_INF):
        add(
            "preload",
            "pre1e5",
            mu,
            1000,
            1,
            {
                **F,
                "protocol.preload_pressure": 1e5,
                "stop.max_steps": 2_000_000,
                "protocol.unload_inertial_number": 1e-2,
            },
        )
    add(
        "preload",
        "pre1e6",
        1.0,
        1000,
        1,
        {**F, "protocol.preload_pressure": 1e6, "stop.max_steps": 2_000_000, "protocol.unload_inertial_number": 1e-2},
    )
    # the same, unloading fast (inertial number 1e-2: faster than sound crosses the box) -- the rows above
    # were run with this before protocol.unload_inertial_number existed
    for pre in (1e5, 1e6):
        for mu in (0.1, 1.0, MU_INF):
            add(
                "preload",
                f"preslow{pre:g}",
                mu,
                1000,
                1,
                {**F, "protocol.preload_pressure": pre, "stop.max_steps": 2_000_000},
                decompress=True,
            )
    # confirmation at N = 2000 (3 seeds, mu = 0.3, 1, inf) and the N = 10^4 cost
    NEW = {**F, "protocol.preload_pressure": 1e5, "stop.max_steps": 3_000_000}
    for mu in (0.3, 1.0, MU_INF):
        for seed in (1, 2, 3):
            add("confirm_new", "new", mu, 2000, seed, NEW)
            add("confirm_fast", "fast", mu, 2000, seed, {**F, "stop.max_steps": 3_000_000})
    # the 1 MPa preload with a fast unload, the cheapest static route at N = 1000, mu = 1 (table 2)
    PRE6 = {**F, "protocol.preload_pressure": 1e6, "protocol.unload_inertial_number": 1e-2, "stop.max_steps": 3_000_000}
    for mu in (0.1, 0.3, 1.0):
        # three seeds where seed 1 of a preload route came near the 3x goal (1e5 at mu = 0.3: 3.6x; 1e6 at mu = 0.1: 2.2x)
        for seed in (1, 2, 3) if mu == 0.3 else (1,):
            add("n10k", "new", mu, 10000, seed, NEW)
        add("n10k", "fast", mu, 10000, 1, {**F, "stop.max_steps": 3_000_000})
        for seed in (1, 2, 3) if mu == 0.1 else (1,):
            add("n10k", "pre1e6", mu, 10000, seed, PRE6)
    # the high-friction end of the same route (2026-12-25): does a 1 MPa preload survive the unload at mu = inf?
    add("n10k", "pre1e6", MU_INF, 10000, 1, PRE6)
    add("fastknobs", "fast_rolling0.01", 1.0, 1000, 1, {**F, "effects.rolling.mu_r": 0.01})
    add(
        "fastknobs",
        "fast_alpha0_e0.1",
        1.0,
        1000,
        1,
        {**F, "effects.local_damping.alpha": 0.0, "effects.hertz.restitution": 0.1},
    )
    for e in (0.1, 0.9):
        add("fastknobs", f"fast_e{e:g}", 1.0, 1000, 1, {**F, "effects.hertz.restitution": e})

    # the elastic-plastic rolling spring (effects.rolling.model = "spring", 2026-12-17) on the default
    def spring(mu_r):
        return {**F, "effects.rolling.mu_r": mu_r, "effects.rolling.model": "spring", "stop.max_steps": 3_000_000}

    for seed in (1, 2, 3):
        for mu_r in (0.01, 0.03, 0.1):
            add("spring", f"spring{mu_r:g}", 1.0, 2000, seed, spring(mu_r))
        for mu in (0.1, 0.3, MU_INF):
            add("spring", "spring0.03", mu, 2000, seed, spring(0.03))
    add("spring", "spring0.03", 0.0, 2000, 1, spring(0.03))
    for mu in (0.1, 1.0, MU_INF):
        add("spring_n10k", "spring0.03", mu, 10000, 1, spring(0.03))
    # the paper's N with more seeds, at the two frictions where the spring matters (2026-12-17)
    for seed in (2, 3):
        for mu in (1.0, MU_INF):
            add("spring_n10k_seeds", "spring0.03", mu, 10000, seed, spring(0.03))
    # a cheaper route with the spring? preload (static at a higher pressure, where the grains are
    # effectively softer and a run needs fewer steps), then unload to 10 kPa (2026-12-17)
    for pre in (1e5, 1e6):
        for unload in (1e-2, 1e-4):
            over = {**spring(0.03), "protocol.preload_pressure": pre, "protocol.unload_inertial_number": unload}
            add("spring_preload", f"spring0.03_pre{int(pre)}_u{unload:g}", 1.0, 2000, 1, over)
    # the cheapest of them (1 MPa, fast unload) on more seeds, at mu = inf, and at N = 1e4
    pre = {**spring(0.03), "protocol.preload_pressure": 1e6, "protocol.unload_inertial_number": 1e-2}
    add("spring_preload_confirm", "spring0.03_pre1000000_u0.01", 1.0, 10000, 1, pre)
    for seed in (2, 3):
        add("spring_preload_confirm", "spring0.03_pre1000000_u0.01", 1.0, 2000, seed, pre)
    for seed in (1, 2, 3):
        add("spring_preload_confirm", "spring0.03_pre1000000_u0.01", MU_INF, 2000, seed, pre)
    add("spring_preload_confirm", "spring0.03_pre1000000_u0.01", MU_INF, 10000, 1, pre)
    # P -> 0 with the rolling spring: does the packing stay static as it is unloaded?
    add("spring_decomp", "spring0.03_decomp", 1.0, 2000, 1, spring(0.03), decompress=True)
    # the spring's dashpot (effects.rolling.damping = η_r, Ai et al.'s type C; 2026-12-22) beside the
    # spring alone (set "spring", μ = 1, μ_r = 0.03): Ai et al.'s 0.3 on three seeds, critical on one
    for seed in (1, 2, 3):
        add(
            "spring_dashpot", "spring0.03_dashpot0.3", 1.0, 2000, seed, {**spring(0.03), "effects.rolling.damping": 0.3}
        )
    add("spring_dashpot", "spring0.03_dashpot1", 1.0, 2000, 1, {**spring(0.03), "effects.rolling.damping": 1.0})
    return R


def _scene(mu, n, seed, over):
    """The rlp-line scene at μ, N, seed with ``over`` (dotted keys) replaced; an override of an
    effect the scene does not declare (effects.background_damping.*, effects.rolling.*) adds it."""
    from relax import Scene
    from relax.scene import _SCHEMA

    sc = Scene.from_toml(SCENE).with_mu(mu)
    params = dict(sc.params)
    eff = set(sc.effects)
    phi = float(over.get("input.phi", sc.phi_init))
    for k, v in over.items():
        if k.startswith("effects."):
            e = k.split(".")[1]
            if e not in eff:
                eff.add(e)
                for kk, (_, d) in _SCHEMA[f"effects.{e}"].items():
                    params.setdefault(f"effects.{e}.{kk}", d)
        if k not in params:
            raise KeyError(k)
        params[k] = v
    params.update({"input.n": n, "input.seed": seed, "input.phi": phi, "output.checkpoint_interval": 1e9})
    sc = dataclasses.replace(sc, params=params, effects=frozenset(eff), n=n, seed=seed, phi_init=phi)
    # once more, now that the overrides may have added the rolling spring (which keeps friction at μ = 0)
    return sc.with_mu(mu)


def phases(trace, p_target, p_tol):
    out = {}
    i1 = next((k for k, t in enumerate(trace) if t["contacts_per_grain"] >= 3.0), len(trace) - 1)
    i2 = next((k for k, t in enumerate(trace) if t["P_pa"] >= (1 - p_tol) * p_target), len(trace) - 1)
    i2 = max(i1, i2)
    last = trace[-1]
    for name, a, b in (("dilute", 0, i1), ("approach", i1, i2), ("creep", i2, len(trace) - 1)):
        ta, tb = trace[a], trace[b]
        out[name] = {"steps": tb["steps"] - ta["steps"], "wall_s": tb["wall_s"] - ta["wall_s"], "phi_end": tb["phi"]}
    out["phi_first_target"] = trace[i2]["phi"]
    out["phi_z3"] = trace[i1]["phi"]
    out["total_steps"] = last["steps"]
    return out


def _Z(engine, scene, mu):
    from relax.contacts import mechanical_coordination

    t = engine.evaluate()
    Z, ratt, _ = mechanical_coordination(engine.n, t["i"], t["j"], scene.rattler_min_contacts(mu))
    return float(Z), int(ratt.sum())


def decompress(engine, scene, mu, targets=(1e3, 1e2, 1e1), max_steps=300_000, I=1e-4):
    """Lower the servo target by decades in the same engine (inertial number cap I), relaxing to
    static equilibrium at each target (the scene's stop criterion, tangential history kept)."""
    from relax import _kernels_step as K

    G = scene.material.shear_modulus
    dbar = 2.0 * float(engine.R.mean())
    ftol, ketol, ptol = (float(scene.params[k]) for k in ("stop.force_tol", "stop.ke_tol", "stop.pressure_tol"))
    rows = []
    for pt in targets:
        pr = pt / G
        engine.prm[K.P_PT] = pr
        engine.prm[K.P_EDOT] = I * math.sqrt(pr) / dbar
        t0 = time.perf_counter()
        s0 = engine.steps
        ok = False
        while engine.steps - s0 < max_steps:
            engine.step(500)
            fr = engine.force_ratio()
            mf = engine.mean_fn_red
            ke = engine.kinetic_energy_red(in_contact_only=True) / engine.n
            ker = ke / (mf * dbar) if mf > 0 else math.inf
            if fr < ftol and ker < ketol and abs(engine.pressure_red - pr) / pr < ptol:
                ok = True
                break
        Z, nr = _Z(engine, scene, mu)
        rows.append(
            {
                "P_target_pa": pt,
                "phi": engine.phi,
                "Z": Z,
                "n_rattlers": nr,
                "converged": ok,
                "steps": engine.steps - s0,
                "wall_s": time.perf_counter() - t0,
                "P_pa": engine.pressure_red * G,
                "force_ratio": engine.force_ratio(),
            }
        )
    return rows


def one(name, spec):
    import relax

    setname, mu, n, seed, over, opt = spec
    scene = _scene(mu, n, seed, over)
    trace = []
    keep = {}
    t0 = time.perf_counter()
    c0 = time.process_time()
    # relax.run in its three steps, to keep the engine for the decompression test below
    state = relax.init(scene)
    # no wall-clock stop (the scene's 1 h would end a long run where the machine's load decides, as it
    # did fast_bg100000_long_mu1_n10000_s1 on 2026-12-25): only stop.max_steps ends a run
    relax.advance(state, max_wall_time=math.inf, progress=False, trace=trace)
    out = relax.to_packing(state)
    keep["engine"] = state.engine
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    info = out.info
    pt = float(scene.params["effects.pressure.target"])
    rec = {
        "name": name,
        "set": setname,
        "mu": mu,
        "n": n,
        "seed": seed,
        "overrides": over,
        "phi": info["phi"],
        "Z": info["Z"],
        "n_rattlers": info["n_rattlers"],
        "steps": info["steps"],
        "wall_s": wall,
        "cpu_s": cpu,
        "converged": info["converged"],
        "stop_reason": info["stop_reason"],
        "max_unbalanced_force_ratio": info["max_unbalanced_force_ratio"],
        "static": bool(
            info["converged"] and info["max_unbalanced_force_ratio"] < float(scene.params["stop.force_tol"])
        ),
        "pressure_pa": info["pressure"],
        "n_holds": info.get("n_holds"),
        "preload_phi": info.get("preload_phi"),
        "preload_steps": info.get("preload_steps"),
        "phases": phases(trace, pt, float(scene.params["stop.pressure_tol"])),
        "trace": trace[:: max(1, len(trace) // 400)],
        "loadavg_start": list(os.getloadavg()),
    }
    if opt.get("decompress"):
        rec["decompress"] = decompress(keep["engine"], scene, mu)
    return rec


def _worker(args):
    name, spec = args
    try:
        return one(name, spec)
    except Exception as exc:  # keep the batch going
        return {"name": name, "error": repr(exc)}


def table(results, names=None):
    rows = [r for r in results.values() if "error" not in r and (names is None or r["name"] in names)]
    print(
        f"{'run':34s} {'phi':>7s} {'Z':>6s} {'ratt':>4s} {'steps':>8s} {'wall':>6s} stat "
        f"{'dil':>7s} {'appr':>7s} {'creep':>8s} {'phi@Pt':>7s}"
    )
    for r in sorted(rows, key=lambda r: (r["set"], r["name"])):
        ph = r["phases"]
        print(
            f"{r['name']:34s} {r['phi']:.4f} {r['Z']:6.3f} {r['n_rattlers']:4d} {r['steps']:8d} "
            f"{r['wall_s']:6.1f} {'yes' if r['static'] else 'NO ':4s} {ph['dilute']['steps']:7d} "
            f"{ph['approach']['steps']:7d} {ph['creep']['steps']:8d} {ph['phi_first_target']:.4f}"
        )
        for d in r.get("decompress", []):
            print(
                f"   P={d['P_target_pa']:>7g} Pa  phi={d['phi']:.5f} Z={d['Z']:.3f} ratt={d['n_rattlers']} "
                f"steps={d['steps']} conv={d['converged']}"
            )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default=None, help="comma-separated sets")
    ap.add_argument("--only", default=None, help="comma-separated run names")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--table", action="store_true", help="print the table of stored results and exit")
    a = ap.parse_args(argv)
    runs = _runs()
    if a.list:
        for k, v in runs.items():
            print(v[0], k)
        return 0
    results = json.loads(OUT.read_text()) if OUT.exists() else {}
    if a.table:
        table(results)
        return 0
    sel = [k for k, v in runs.items() if a.set and v[0] in a.set.split(",")]
    sel += [k for k in (a.only.split(",") if a.only else []) if k in runs and k not in sel]
    todo = [k for k in sel if a.force or k not in results or "error" in results[k]]
    print(f"{len(todo)} runs: {todo}", flush=True)
    import multiprocessing as mp

    from benchmarks._machine import machine  # noqa: F401  (needs PYTHONPATH=.)

    with mp.get_context("spawn").Pool(a.jobs, maxtasksperchild=1) as pool:
        for rec in pool.imap_unordered(_worker, [(k, runs[k]) for k in todo]):
            results = json.loads(OUT.read_text()) if OUT.exists() else {}
            rec["machine"] = machine()
            results[rec["name"]] = rec
            OUT.parent.mkdir(exist_ok=True)
            OUT.write_text(json.dumps(results, indent=1, default=float))
            if "error" in rec:
                print(f"{rec['name']}: ERROR {rec['error']}", flush=True)
            else:
                print(
                    f"{rec['name']}: phi={rec['phi']:.4f} Z={rec['Z']:.3f} steps={rec['steps']} "
                    f"wall={rec['wall_s']:.1f}s static={rec['static']}",
                    flush=True,
                )
    table(results, set(sel))
    return 0


if __name__ == "__main__":
    sys.exit(main())
