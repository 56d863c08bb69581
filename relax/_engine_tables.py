"""The contact tables of an :class:`relax.engine.Engine`: its force network as the packing file stores it.

:func:`contact_table` lists the grain-grain contacts recorded by the engine's last force
evaluation (``Engine.step(0, record=True)``, which :meth:`relax.engine.Engine.evaluate` runs
on a freshly rebuilt list); :func:`wall_table` the contacts with the floor and the lid of a
scene with gravity.  Grain indices and per-grain rows are in the input order; lengths in
the input packing's length unit, forces in N.  Pure array bookkeeping: nothing here
computes a force.
"""

from __future__ import annotations

import numpy as np


def contact_table(engine) -> dict:
    """The grain-grain contacts of the engine's last recorded force evaluation.

    Parameters
    ----------
    engine : relax.engine.Engine
        After ``step(0, record=True)`` (see :meth:`relax.engine.Engine.evaluate`).

    Returns
    -------
    dict
        ``i, j`` (int64, input order), ``shift`` (M,3 int32; x_j + shift·L − x_i is the
        separation), ``overlap`` (M, length unit), ``fn`` (M,3, N: normal force on j from i),
        ``ft`` (M,3, N: tangential force on j from i), ``sliding`` (M, bool), ``rij`` (M,3,
        length unit); with rolling resistance also ``rolling_torque`` (M,3, N·m: the rolling
        torque on j from i, on i minus it) and ``rolling_full`` (M, bool: |M_r| = μ_r R* F_n).
    """
    on = np.flatnonzero(engine.rec_on[: engine.start[-1]])
    rows = np.repeat(np.arange(engine.n, dtype=np.int64), np.diff(engine.start))
    i = rows[on]
    j = engine.nbj[on].astype(np.int64)
    shift = engine.nbs[on].astype(np.int32)
    rij = engine.x[j] + shift * engine.box - engine.x[i]
    table = {
        "i": engine.order[i],
        "j": engine.order[j],
        "shift": shift,
        "overlap": engine.rec_ov[on].copy(),
        "fn": engine.rec_fn[on] * engine.force_n,
        "ft": engine.rec_ft[on] * engine.force_n,
        "sliding": engine.rec_slide[on].copy(),
        "rij": rij,
    }
    if engine.roll:
        table["rolling_torque"] = engine.rec_mr[on] * engine.energy_j
        table["rolling_full"] = engine.rec_rfull[on].copy()
    return table


def wall_table(engine) -> dict:
    """Per-grain contacts with the gravity walls at the engine's last recorded evaluation (input order).

    Parameters
    ----------
    engine : relax.engine.Engine
        With gravity walls, after :meth:`relax.engine.Engine.evaluate`.

    Returns
    -------
    dict
        As :meth:`relax.engine.Engine.wall_table`: ``wall_contact``, ``wall_overlap``,
        ``wall_fn``, ``wall_ft``, ``wall_sliding``; with rolling resistance also
        ``wall_rolling_torque`` (N, 2, 3, N·m: the rolling torque on the grain) and
        ``wall_rolling_full`` (N, 2, bool); column 0 the floor, column 1 the lid.

    Raises
    ------
    ValueError
        Without gravity walls, or before the first evaluation.
    """
    if not engine.grav:
        raise ValueError("wall_table: this scene has no walls (effects.gravity absent)")
    if engine.rec_w.shape[0] != engine.n:
        raise ValueError("wall_table: no recorded forces; call evaluate() first")
    r = engine.to_input_order(engine.rec_w)
    fn = np.zeros((engine.n, 2, 3))
    fn[:, 0, 2] = r[:, 0, 2]
    fn[:, 1, 2] = -r[:, 1, 2]
    ft = np.zeros((engine.n, 2, 3))
    ft[:, :, :2] = r[:, :, 3:5]
    table = {
        "wall_contact": r[:, :, 0] > 0,
        "wall_overlap": r[:, :, 1].copy(),
        "wall_fn": fn * engine.force_n,
        "wall_ft": ft * engine.force_n,
        "wall_sliding": r[:, :, 5] > 0,
    }
    if engine.roll:
        mr = np.zeros((engine.n, 2, 3))
        mr[:, :, :2] = -r[:, :, 6:7] * r[:, :, 7:9]
        table["wall_rolling_torque"] = mr * engine.energy_j
        table["wall_rolling_full"] = r[:, :, 9] > 0
    return table
