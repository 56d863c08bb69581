"""A validated sweep file as a value: :class:`SweepConfig`, and the μ labels of run ids.

:mod:`compare.sweep.config` parses and checks the file and builds this object; everything
after it (the plan, the runs, the index) reads only this.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """A validated sweep file.

    Attributes
    ----------
    path : Path or None
        The sweep file (None for a config built from a string).
    name : str
        Sweep name (default: the file stem).
    output : Path
        Output folder (relative paths are relative to the current directory).
    n : tuple of int
        Particle numbers N.
    seeds : tuple of int
        Seeds; the LS packing and the RLP random start of seed s use seed s.
    mu : tuple of float
        Friction coefficients (``math.inf`` allowed).
    mu_inf : float
        Finite μ passed to the relaxer for μ = ∞.
    protocols : tuple of str
        Subset of ``("rcp", "rlp")``.
    runner : str
        ``"module:function"`` of the run function (see :func:`compare.sweep.runs.pipeline_runner`).
    allow_unconverged : bool
        If False (default), a relaxation that reports ``converged = False`` counts
        against the exit status.
    generator : dict
        Keyword arguments of ``hardpack.generate`` for the shared LS packings
        (empty when ``packing`` is given).
    rcp_scene, rlp_scene : Path or None
        Scene files of the two protocols (absolute).
    relax_options : dict
        Extra keyword arguments of ``relax.run``.
    analysis : bool
        Analyse each packing with ``compare.analyze``.
    analysis_options : dict
        Keyword arguments of ``compare.analyze``.
    report : bool
        Draw the report with ``compare.report`` at the end.
    dask : dict
        ``workers``, ``threads_per_worker``, ``retries``, ``allowed_failures``,
        ``scheduler``, ``memory_limit``.
    packing : Path or None
        ``[generator] packing``: an existing LS packing file (absolute) used as the
        LS run's packing instead of generating one; only with one N and one seed.
    """

    path: Path | None
    name: str
    output: Path
    n: tuple
    seeds: tuple
    mu: tuple
    mu_inf: float
    protocols: tuple
    runner: str
    allow_unconverged: bool
    generator: dict
    rcp_scene: Path | None
    rlp_scene: Path | None
    relax_options: dict
    analysis: bool
    analysis_options: dict
    report: bool
    dask: dict
    packing: Path | None = None

    def mu_value(self, mu: float) -> float:
        """The finite μ handed to the relaxer (``mu_inf`` for ∞)."""
        return self.mu_inf if math.isinf(mu) else float(mu)

    def to_dict(self) -> dict:
        """A JSON-able summary (μ = ∞ written as ``"inf"``)."""
        d = dataclasses.asdict(self)
        for k in ("path", "output", "rcp_scene", "rlp_scene", "packing"):
            d[k] = None if d[k] is None else str(d[k])
        d["mu"] = [mu_label(m) if math.isinf(m) else m for m in self.mu]
        for k in ("n", "seeds", "protocols"):
            d[k] = list(d[k])
        return d


def mu_label(mu: float) -> str:
    """The μ part of a run id: ``0``, ``0.001``, ``10``, ``inf``."""
    return "inf" if math.isinf(mu) else format(float(mu), "g")
