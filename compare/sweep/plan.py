"""The runs of a sweep: :class:`RunSpec` and :func:`expand_runs` (N × seed × protocol × μ).

A sweep is the cross product N × seed × protocol × μ.  Each element is one *run*
(one relaxed packing); RCP runs additionally depend on one shared
Lubachevsky–Stillinger (LS) packing per (N, seed), which is its own run of kind
``"ls"``.  Each run carries a *key*, a hash of everything that determines its
output; resume (:mod:`compare.sweep.index`) compares it with the key in a finished file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from .config import SweepConfig, mu_label


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: what a worker needs to make one packing file.

    Attributes
    ----------
    id : str
        Stable id, e.g. ``ls_n2000_s1``, ``rcp_n2000_s1_mu0.1``, ``rlp_n2000_s3_muinf``;
        also the file name stem.
    kind : {"ls", "rcp", "rlp"}
        ``ls``: a jammed LS packing (input of the RCP line); ``rcp``/``rlp``: a relaxation.
    n, seed : int
    mu : float or None
        Friction coefficient (``math.inf`` allowed); None for ``ls``.
    mu_value : float or None
        Finite μ given to the relaxer (``mu_inf`` for ∞).
    depends : tuple of str
        Ids of the runs whose files this one reads (the LS packing for ``rcp``).
    scene : str or None
        Scene file of a relaxation.
    options : dict
        Keyword arguments for the stage (``hardpack.generate`` or ``relax.run``).
    key : str
        Hash of everything that determines the run's output; a file made with
        another key is not this run's result.
    inputs : tuple of (str, str)
        ``(name, path)`` of input files, filled by the engine (``("ls", path)``).
    source : str or None
        For an ``ls`` run of a sweep with ``[generator] packing``: the packing file
        (absolute) that the engine copies as this run's output instead of calling
        the runner.
    source_hash : str or None
        Content hash of ``source`` when the runs were expanded (part of ``key``).
    """

    id: str
    kind: str
    n: int
    seed: int
    mu: float | None
    mu_value: float | None
    depends: tuple
    scene: str | None
    options: dict
    key: str
    inputs: tuple = ()
    source: str | None = None
    source_hash: str | None = None

    @property
    def protocol(self) -> str | None:
        return None if self.kind == "ls" else self.kind

    def input(self, name: str) -> str:
        """Path of input ``name`` (e.g. ``"ls"``)."""
        for k, v in self.inputs:
            if k == name:
                return v
        raise KeyError(f"run {self.id} has no input {name!r}")

    def with_inputs(self, **paths) -> RunSpec:
        return dataclasses.replace(self, inputs=tuple(sorted((k, str(v)) for k, v in paths.items())))


def file_hash(path: Path | None) -> str | None:
    if path is None or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _key(payload: dict) -> str:
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand_runs(config: SweepConfig) -> list[RunSpec]:
    """Expand a sweep into its runs, dependencies first.

    The LS packings (one per (N, seed), only if ``"rcp"`` is among the
    protocols) come first, then for each N, seed, protocol and μ one
    relaxation.  Ids are stable: they depend only on (kind, N, seed, μ).
    With ``[generator] packing`` the one LS run copies that file
    (``RunSpec.source``) and its key holds the file's content hash, so a
    changed file invalidates it and the RCP runs built on it.

    Returns
    -------
    list of RunSpec
    """
    runs: list[RunSpec] = []
    analysis = {"enabled": config.analysis, "options": config.analysis_options}
    ls_keys = {}
    if "rcp" in config.protocols:
        for n in config.n:
            for seed in config.seeds:
                rid = f"ls_n{n}_s{seed}"
                source = source_hash = None
                if config.packing is not None:
                    # a copied file: its content (not the runner, which is not called) determines the run
                    source, source_hash = str(config.packing), file_hash(config.packing)
                    key = _key({"kind": "ls", "n": n, "seed": seed, "packing": source_hash, "analysis": analysis})
                else:
                    key = _key(
                        {
                            "kind": "ls",
                            "n": n,
                            "seed": seed,
                            "generator": config.generator,
                            "runner": config.runner,
                            "analysis": analysis,
                        }
                    )
                ls_keys[(n, seed)] = (rid, key)
                runs.append(
                    RunSpec(
                        id=rid,
                        kind="ls",
                        n=n,
                        seed=seed,
                        mu=None,
                        mu_value=None,
                        depends=(),
                        scene=None,
                        options=dict(config.generator),
                        key=key,
                        source=source,
                        source_hash=source_hash,
                    )
                )
    for n in config.n:
        for seed in config.seeds:
            for proto in config.protocols:
                scene = config.rcp_scene if proto == "rcp" else config.rlp_scene
                scene_hash = file_hash(scene)
                for mu in config.mu:
                    rid = f"{proto}_n{n}_s{seed}_mu{mu_label(mu)}"
                    depends = (ls_keys[(n, seed)][0],) if proto == "rcp" else ()
                    dep_keys = [ls_keys[(n, seed)][1]] if proto == "rcp" else []
                    mu_value = config.mu_value(mu)
                    key = _key(
                        {
                            "kind": proto,
                            "n": n,
                            "seed": seed,
                            "mu": mu_value,
                            "scene": scene_hash,
                            "relax": config.relax_options,
                            "depends": dep_keys,
                            "runner": config.runner,
                            "analysis": analysis,
                        }
                    )
                    runs.append(
                        RunSpec(
                            id=rid,
                            kind=proto,
                            n=n,
                            seed=seed,
                            mu=mu,
                            mu_value=mu_value,
                            depends=depends,
                            scene=None if scene is None else str(scene),
                            options=dict(config.relax_options),
                            key=key,
                        )
                    )
    return runs


def select_runs(specs: list[RunSpec], patterns) -> list[RunSpec]:
    """The runs whose ids match any of ``patterns``, with the runs they depend on, in plan order.

    Parameters
    ----------
    specs : list of RunSpec
        The sweep's runs (:func:`expand_runs`).
    patterns : iterable of str
        Shell-style patterns (:mod:`fnmatch`, case-sensitive) over run ids, e.g.
        ``rlp_n10000_s2_*`` or ``*_mu1``.  A selected RCP run brings its LS packing along.

    Returns
    -------
    list of RunSpec
        A sub-list of ``specs`` (same order, dependencies first).

    Raises
    ------
    ValueError
        A pattern matches no run of the sweep (the message lists some ids).
    """
    import fnmatch

    patterns = list(patterns)
    by_id = {s.id: s for s in specs}
    chosen: set[str] = set()
    for pat in patterns:
        hits = [s.id for s in specs if fnmatch.fnmatchcase(s.id, pat)]
        if not hits:
            some = ", ".join(s.id for s in specs[:3]) + (", ..." if len(specs) > 3 else "")
            raise ValueError(
                f"--only {pat!r}: no run of this sweep has a matching id (its ids look like {some}); "
                "patterns use * and ? over the whole id"
            )
        chosen.update(hits)
    stack = list(chosen)
    while stack:  # the runs a chosen run reads (LS packings of RCP runs)
        for dep in by_id[stack.pop()].depends:
            if dep not in chosen:
                chosen.add(dep)
                stack.append(dep)
    return [s for s in specs if s.id in chosen]
