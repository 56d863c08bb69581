"""The LS driver state object and its checkpoint file (write the state, read it back).

Field shapes and units (internal units: the length unit is the mean diameter
at the last length rescale, so σ stays within ~1 % of 1; time in units of
that length × sqrt(m/kT) with unit masses and kT = 1):

=====================  ==============  ==============================================
field                  shape, dtype    meaning
=====================  ==============  ==============================================
positions              (N, 3) float64  centres, wrapped into [0, L)
velocities             (N, 3) float64  velocities (total momentum ≈ 0)
diameters              (N,) float64    relative diameters a_i (mean 1); d_i = a_i σ
box                    (3,) float64    box lengths
sigma                  float           mean diameter scale σ
time                   float           simulated time since init (reduced units)
collisions             int             collisions processed since init
pressure_history       list of rows    (time, collisions, φ, p) per window
params                 dict            generator parameters (provenance)
wall_time_s            float           seconds spent in ``run`` so far
stop_reason            str or None     why the last ``run`` stopped
sigma_start            float           σ at init, in current units ("no_free_volume" test)
neighbour_capacity     int             neighbour-list slots per particle (grown on overflow)
=====================  ==============  ==============================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .checkpoint import CheckpointError, read_checkpoint, write_checkpoint


@dataclass
class LSState:
    """State of a Lubachevsky–Stillinger run (see the module table for fields)."""

    positions: np.ndarray
    velocities: np.ndarray
    diameters: np.ndarray
    box: np.ndarray
    sigma: float = 1.0
    time: float = 0.0
    collisions: int = 0
    pressure_history: list = field(default_factory=list)
    params: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    stop_reason: str | None = None
    sigma_start: float = 1.0  # σ when the run began, in current units (for "no_free_volume")
    neighbour_capacity: int = 0

    @property
    def n(self) -> int:
        return self.positions.shape[0]

    @property
    def phi(self) -> float:
        """Volume fraction Σ (π/6) d_i³ / V."""
        d = self.diameters * self.sigma
        return float(np.pi / 6.0 * np.sum(d**3) / np.prod(self.box))

    @property
    def reduced_pressure(self) -> float:
        """p = PV/(NkT) of the last window (nan before any window)."""
        return float(self.pressure_history[-1][3]) if self.pressure_history else float("nan")


def save_state(state: LSState, path) -> None:
    """Write ``state`` to ``path`` atomically, in the shared checkpoint layout
    (:mod:`hardpack.checkpoint`, stage ``"ls"``): the checkpoint is complete or absent."""
    arrays = {key: np.asarray(getattr(state, key)) for key in ("positions", "velocities", "diameters", "box")}
    arrays["pressure_history"] = np.asarray(state.pressure_history, dtype=np.float64).reshape(-1, 4)
    header = dict(
        sigma=state.sigma,
        time=state.time,
        collisions=int(state.collisions),
        wall_time_s=state.wall_time_s,
        stop_reason=state.stop_reason,
        sigma_start=state.sigma_start,
        neighbour_capacity=int(state.neighbour_capacity),
        params=state.params,
    )
    write_checkpoint(path, "ls", arrays, header)


def load_state(path) -> LSState:
    """Read a checkpoint written by :func:`save_state`.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        (:class:`hardpack.checkpoint.CheckpointError`) Not an LS checkpoint of this layout and
        version, or damaged; the message names the file and says to start afresh (``--force``).
    """
    fix = "start afresh (--force)"
    arrays, s = read_checkpoint(path, "ls", fix=fix)
    try:
        return LSState(
            positions=arrays["positions"],
            velocities=arrays["velocities"],
            diameters=arrays["diameters"],
            box=arrays["box"],
            sigma=float(s["sigma"]),
            time=float(s["time"]),
            collisions=int(s["collisions"]),
            pressure_history=[list(r) for r in arrays["pressure_history"]],
            params=dict(s["params"]),
            wall_time_s=float(s["wall_time_s"]),
            stop_reason=s["stop_reason"],
            sigma_start=float(s["sigma_start"]),
            neighbour_capacity=int(s["neighbour_capacity"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        what = f"{type(exc).__name__}: {exc}"
        raise CheckpointError(f"checkpoint {path}: incomplete or damaged ({what}); {fix}") from None
