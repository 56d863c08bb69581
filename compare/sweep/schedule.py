"""Which run a free worker takes next, and how long a sweep takes on W workers.

The order of the queue changes no result: every run is its own deterministic computation
that reads only the files of the runs it depends on. It changes when the sweep ends. Two
orders (``[dask] order``, ``coordinon sweep --order``):

``"plan"`` (the default)
    The plan's order (LS packings, then N, seed, line, μ; :func:`~compare.sweep.plan.expand_runs`),
    so that the first lines of the report fill early.
``"longest"``
    Longest path first: each run's priority is its own expected wall time plus the longest chain
    of runs that wait for it (list scheduling by *bottom level*, Graham's longest-processing-time
    rule on a dependency graph). The expected times come from an earlier index of this sweep or a
    similar one (:func:`run_costs`). On many workers this keeps the long runs from starting last.

:func:`estimate` replays the scheduler's choices on W workers of equal speed (a free worker takes
the highest-priority run whose dependencies have ended), for either order, with those times.
It is a plan, not a measurement: the times are those of the machine and load that made the
earlier index.
"""

from __future__ import annotations

import dataclasses
import heapq

from .config import mu_label
from .merge import FINISHED, source_index
from .plan import RunSpec

ORDERS = ("plan", "longest")


def read_costs(source) -> list[dict]:
    """Rows of an earlier sweep's index (a folder or its ``index.jsonl``) that carry a wall time.

    Raises
    ------
    FileNotFoundError
        ``source`` is neither a sweep folder nor an index file.
    """
    _, rows = source_index(source, "costs")
    return [r for r in rows if r.get("status") in FINISHED and isinstance(r.get("wall_s"), (int, float))]


def _mu_text(mu) -> str | None:
    if mu is None:
        return None
    return mu if isinstance(mu, str) else mu_label(float(mu))


def run_costs(specs: list[RunSpec], rows: list[dict]) -> dict[str, float | None]:
    """Expected wall time (s) of each run, from the finished rows of an earlier index.

    In this order: the row with the run's id; else the mean over the rows of the same kind, N and
    μ (other seeds); else the mean over the same kind and μ at another N, scaled by N / N_row (a
    step costs ∝ N; how many steps a run needs also changes with N, so this is a rough guess);
    else None (unknown).
    """
    by_id = {r["id"]: float(r["wall_s"]) for r in rows}
    groups: dict[tuple, list[float]] = {}
    scaled: dict[tuple, list[tuple[float, int]]] = {}
    for r in rows:
        mu = _mu_text(r.get("mu"))
        groups.setdefault((r["kind"], r["n"], mu), []).append(float(r["wall_s"]))
        scaled.setdefault((r["kind"], mu), []).append((float(r["wall_s"]), int(r["n"])))
    out: dict[str, float | None] = {}
    for s in specs:
        mu = _mu_text(s.mu)
        if s.id in by_id:
            out[s.id] = by_id[s.id]
        elif (s.kind, s.n, mu) in groups:
            g = groups[(s.kind, s.n, mu)]
            out[s.id] = sum(g) / len(g)
        elif (s.kind, mu) in scaled:
            g = scaled[(s.kind, mu)]
            out[s.id] = sum(w * s.n / n for w, n in g) / len(g)
        else:
            out[s.id] = None
    return out


def _filled(specs: list[RunSpec], costs: dict) -> dict[str, float]:
    """Costs with the unknown ones set to the largest known one (1 s if none is known): an unknown
    run is taken as a long one, so that ``"longest"`` starts it early rather than last."""
    known = [c for c in (costs.get(s.id) for s in specs) if c is not None]
    top = max(known) if known else 1.0
    return {s.id: (top if costs.get(s.id) is None else float(costs[s.id])) for s in specs}


def bottom_levels(specs: list[RunSpec], costs: dict) -> dict[str, float]:
    """Each run's cost plus the longest chain of runs that depend on it (s)."""
    cost = _filled(specs, costs)
    children: dict[str, list[str]] = {s.id: [] for s in specs}
    for s in specs:
        for d in s.depends:
            if d in children:
                children[d].append(s.id)
    level: dict[str, float] = {}
    for s in reversed(specs):  # the plan lists dependencies first
        level[s.id] = cost[s.id] + max((level[c] for c in children[s.id]), default=0.0)
    return level


def priorities(todo: list[RunSpec], specs: list[RunSpec], order: str = "plan", costs: dict | None = None) -> dict:
    """Dask priority of each run to do (a higher one starts first), for ``order``.

    Parameters
    ----------
    todo : list of RunSpec
        The runs to make, in plan order.
    specs : list of RunSpec
        All the sweep's runs (the dependency graph).
    order : {"plan", "longest"}
    costs : dict, optional
        Expected wall time per run id (:func:`run_costs`); needed by ``"longest"``.
    """
    if order not in ORDERS:
        raise ValueError(f"order: expected one of {list(ORDERS)}, got {order!r}")
    ranked = list(todo)
    if order == "longest":
        if costs is None:
            raise ValueError(
                'order = "longest" needs the runs\' expected wall times: give costs (--costs INDEX, or '
                "[dask] costs in the sweep file), an earlier index of this sweep or a similar one"
            )
        level = bottom_levels(specs, costs)
        plan_rank = {s.id: k for k, s in enumerate(todo)}
        ranked.sort(key=lambda s: (-level[s.id], plan_rank[s.id]))
    return {s.id: len(ranked) - k for k, s in enumerate(ranked)}


@dataclasses.dataclass
class Estimate:
    """A replayed schedule (:func:`estimate`).

    Attributes
    ----------
    workers : int
    order : str
    wall_s : float
        When the last run ends (s).
    busy_s : float
        Sum of the runs' expected wall times (s): ``wall_s ≥ busy_s / workers``.
    longest_s : float
        The longest chain of dependent runs (s): ``wall_s ≥ longest_s``.
    start, end : dict
        Per run id, its start and end (s from the sweep's start).
    unknown : list of str
        Runs without a cost, taken as the largest known one.
    """

    workers: int
    order: str
    wall_s: float
    busy_s: float
    longest_s: float
    start: dict
    end: dict
    unknown: list

    @property
    def efficiency(self) -> float:
        """busy / (workers × wall): 1 when no worker waits."""
        return self.busy_s / (self.workers * self.wall_s) if self.wall_s > 0 else 1.0


def estimate(specs: list[RunSpec], costs: dict, workers: int, order: str = "plan", done=()) -> Estimate:
    """Replay the sweep on ``workers`` workers of equal speed with the expected times ``costs``.

    A run becomes ready when the runs it depends on have ended; a free worker takes the ready run
    of highest priority (:func:`priorities`), as the engine's Dask queue does. Runs in ``done``
    are finished already and cost nothing.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    done = set(done)
    todo = [s for s in specs if s.id not in done]
    cost = _filled(todo, costs)
    unknown = [s.id for s in todo if costs.get(s.id) is None]
    prio = priorities(todo, specs, order, costs)
    ids = {s.id for s in todo}
    deps = {s.id: [d for d in s.depends if d in ids] for s in todo}
    waiting_on = {i: len(d) for i, d in deps.items()}
    children: dict[str, list[str]] = {i: [] for i in ids}
    for i, ds in deps.items():
        for d in ds:
            children[d].append(i)
    ready = [(-prio[i], i) for i in (s.id for s in todo) if waiting_on[i] == 0]
    heapq.heapify(ready)
    running: list[tuple[float, str]] = []  # (end, id)
    start: dict[str, float] = {}
    end: dict[str, float] = {}
    t = 0.0
    while ready or running:
        while ready and len(running) < workers:
            _, i = heapq.heappop(ready)
            start[i] = t
            heapq.heappush(running, (t + cost[i], i))
        t, i = heapq.heappop(running)
        end[i] = t
        for c in children[i]:
            waiting_on[c] -= 1
            if waiting_on[c] == 0:
                heapq.heappush(ready, (-prio[c], c))
    level = bottom_levels(todo, cost)
    return Estimate(
        workers=workers,
        order=order,
        wall_s=max(end.values(), default=0.0),
        busy_s=float(sum(cost.values())),
        longest_s=max(level.values(), default=0.0),
        start=start,
        end=end,
        unknown=unknown,
    )


def estimate_table(specs, costs, workers_list, done=()) -> list[dict]:
    """:func:`estimate` for each worker count and both orders, as rows for printing."""
    rows = []
    for w in workers_list:
        a = estimate(specs, costs, w, "plan", done)
        b = estimate(specs, costs, w, "longest", done)
        rows.append(
            {
                "workers": w,
                "plan_h": a.wall_s / 3600,
                "longest_h": b.wall_s / 3600,
                "bound_h": max(a.busy_s / w, a.longest_s) / 3600,
                "efficiency_plan": a.efficiency,
                "efficiency_longest": b.efficiency,
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """The table of :func:`estimate_table` as text (hours)."""
    lines = ["workers | plan order h | longest first h | lower bound h", "---|---|---|---"]
    for r in rows:
        lines.append(f"{r['workers']} | {r['plan_h']:.2f} | {r['longest_h']:.2f} | {r['bound_h']:.2f}")
    return "\n".join(lines)
