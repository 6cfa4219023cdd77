"""Column generation at one node, and the column-generation bound of an instance.

Each round solves the restricted master LP (:mod:`.master`) and prices heuristically
(beam-limited labels) at the Wentges-smoothed duals ``α·centre + (1 − α)·LP duals`` (the
centre is the LP duals with the best Lagrangian bound so far); only when that finds nothing
does it price exactly, at the LP duals (exact pricing at a smoothed point often finds
nothing for the LP: a wasted exact round). Every exact pricing at
multipliers y gives the Lagrangian bound ``L(y) = Σ_rows y·rhs + Σ_c count_c·max(0, best
reduced profit of class c)`` (:meth:`.master.Master.lagrangian`), valid whatever y; the
node's bound is the smallest one met, which equals the LP value once no route prices out.
So a run stopped early still returns a valid bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from mrta_opt.budget import MaxRuntime
from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.branching import Node, root
from mrta_opt.budget.interrupt import Interrupted, check
from mrta_opt.solvers.colgen.master import LpSolution, Master
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import RobotClass, Route, classes_of, make_route
from mrta_opt.solvers.colgen.timing import Timing


@dataclass(frozen=True)
class ColgenParams:
    #: ng-neighbourhood size (the task itself and its nearest tasks; at most 8).
    ng_size: int = 8
    #: Wentges smoothing weight α of the stability centre (0 = plain Kelley column generation).
    smoothing: float = 0.3
    #: Labels kept per task and level by the heuristic pricing.
    beam: int = 6
    #: Routes added per class and round at most.
    columns_per_class: int = 20
    #: An exact pricing holding more labels than this stops (the bound of that round is lost).
    max_labels: int = 3_000_000
    #: Column generation stops when the Lagrangian bound is within this (relative) of the LP.
    cg_tol: float = 1e-7
    #: The labelling's implementation: "numba" (compiled hot loops) or "numpy" (the reference);
    #: both price the same columns ("numba" runs on numpy while its kernels are not loaded and
    #: the time limit is short: :data:`.labels.JIT_MIN_S`).
    pricing: str = "numba"

    def __post_init__(self) -> None:
        if not 1 <= self.ng_size <= 8:
            raise ValueError("ng_size must be in [1, 8]")
        if not 0 <= self.smoothing < 1:
            raise ValueError("smoothing must be in [0, 1)")
        if self.beam < 1 or self.columns_per_class < 1 or self.max_labels < 1:
            raise ValueError("beam, columns_per_class and max_labels must be >= 1")
        if not 0 <= self.cg_tol < 1:
            raise ValueError("cg_tol must be in [0, 1)")
        if self.pricing not in ("numba", "numpy"):
            raise ValueError('pricing must be "numba" or "numpy"')


@dataclass
class Pool:
    """Every route generated so far (all nodes share it)."""

    routes: list[Route] = field(default_factory=list)
    keys: set = field(default_factory=set)

    def add(self, routes: list[Route]) -> list[Route]:
        new = []
        for r in routes:
            key = (r.klass, r.tasks)
            if key not in self.keys:
                self.keys.add(key)
                self.routes.append(r)
                new.append(r)
        return new


@dataclass
class NodeResult:
    bound: float  # valid upper bound on the node's optimum
    lp: LpSolution | None
    master: Master
    converged: bool  # the LP is optimal over all routes (bound = LP value)
    stopped: str = ""  # "", "deadline", "labels", "pruned"
    rounds: int = 0
    exact_rounds: int = 0
    added: int = 0


def seed_routes(
    instance: Instance,
    classes: list[RobotClass],
    plan=None,
    deadline: float = float("inf"),
    timing: Timing | None = None,
) -> list[Route]:
    """Starting columns: every single-task route worth something, and the routes of ``plan``
    (:class:`~mrta_opt.budget.interrupt.Interrupted` past ``deadline``, checked per class); with ``timing``
    only routes a robot of the class can complete by the horizon."""
    out = []
    for cls in classes:
        check(deadline)
        for j in np.flatnonzero(cls.fits):
            r = make_route(instance, cls, (j,))
            if r.value > 0 and (timing is None or timing.feasible(cls.robots[0], r.tasks)):
                out.append(r)
    if plan is not None:
        cls_of = {i: c for c in classes for i in c.robots}
        for i, tasks in enumerate(plan):
            if len(tasks) and (timing is None or timing.feasible(i, tasks)):
                out.append(make_route(instance, cls_of[i], tasks))
    return out


def big_m(instance: Instance) -> float:
    return 10.0 * (float(instance.reward.sum()) + 1.0)


def solve_node(
    instance: Instance,
    classes: list[RobotClass],
    pricer: Pricer,
    pool: Pool,
    node: Node,
    p: ColgenParams,
    deadline: float,
    *,
    prune_at: float = -np.inf,
    fleet: int | None = None,
    seed: int = 0,
    log: list | None = None,
    time_row=None,
    cuts=(),
) -> NodeResult:
    """``time_row``: (A, D) of the master's active-time row, ``cuts``: its subset-row cuts
    (:class:`.master.Master`)."""
    n = instance.n
    master = Master(
        n,
        list(node.class_hi),
        list(node.class_lo),
        fleet,
        list(node.rows),
        big_m(instance),
        seed,
        time_row=time_row,
        cuts=cuts,
    )
    master.add([r for r in pool.routes if node.allows(r, n)])
    in_master = {(r.klass, r.tasks) for r in master.routes}
    best_l = node.bound
    centre = None
    res = NodeResult(best_l, None, master, False)
    t0 = time.perf_counter()

    def improving(routes: list[Route], y: np.ndarray) -> list[Route]:
        out = []
        for r in routes:
            key = (r.klass, r.tasks)
            if key in in_master:
                continue
            if master.reduced_cost(r, y) > 1e-9 * (1.0 + abs(r.value)):
                in_master.add(key)
                out.append(r)
        return out

    while True:
        now = time.perf_counter()
        if now > deadline:
            res.stopped = "deadline"
            break
        lp = master.solve(deadline - now)
        res.lp = lp
        if not lp.optimal:
            res.stopped = "deadline" if time.perf_counter() > deadline else "lp"
            break
        res.rounds += 1
        tol = p.cg_tol * max(1.0, abs(lp.value))
        if best_l <= lp.value + tol:
            res.converged = True
            break
        if best_l <= prune_at:
            res.stopped = "pruned"
            break
        y_lp = lp.duals
        mc = p.columns_per_class
        # heuristic pricing at the smoothed duals
        y = master.clip(p.smoothing * centre + (1 - p.smoothing) * y_lp) if centre is not None else y_lp
        heur = pricer.price(
            y, master, node, exact=False, beam=p.beam, max_columns=mc, deadline=deadline, max_labels=p.max_labels
        )
        new = improving(heur.routes, y_lp) if heur is not None else []
        if not new:  # exact pricing at the LP duals: a Lagrangian bound, and the proof when empty
            out = pricer.price(
                y_lp, master, node, exact=True, beam=None, max_columns=mc, deadline=deadline, max_labels=p.max_labels
            )
            if out is None or out.upper is None:
                res.stopped = "deadline" if time.perf_counter() > deadline else "labels"
                break
            res.exact_rounds += 1
            lag = master.lagrangian(y_lp, out.upper)
            if lag < best_l or centre is None:
                best_l, centre = min(best_l, lag), y_lp
            new = improving(out.routes, y_lp)
            if log is not None:
                log.append((round(time.perf_counter() - t0, 3), "exact", lp.value, lag, len(new)))
            if not new:
                res.converged = True  # nothing prices out at the LP duals: the LP is optimal
                break
        master.add(new)
        pool.add(new)
        res.added += len(new)
    res.bound = min(best_l, node.bound)
    return res


@dataclass(frozen=True)
class BoundResult:
    value: float  # valid upper bound on the static optimum
    converged: bool  # column generation finished: value = LP optimum over all ng-routes
    lp_value: float | None
    seconds: float
    rounds: int
    exact_rounds: int
    columns: int


def trivial_bound(instance: Instance, classes: list[RobotClass], timing: Timing | None = None) -> float:
    """Every task that fits some robot (and, with ``timing``, that it can complete first by the
    horizon), at its full reward (all costs are >= 0)."""
    fits = np.zeros(instance.n, dtype=bool)
    for c in classes:
        fits |= c.fits & (timing.first(c.robots[0]) <= timing.horizon if timing is not None else True)
    return float(instance.reward[fits].sum())


def colgen_bound(
    instance: Instance,
    *,
    time_limit: float = 60.0,
    params: ColgenParams | None = None,
    plan=None,
    seed: int = 0,
    fleet: int | None = None,
    timed: bool = False,
) -> BoundResult:
    """The column-generation (root LP over ng-routes) upper bound of the static problem.

    ``plan`` (index routes) seeds the columns; ``fleet`` adds the row "at most ``fleet`` routes
    in all" (a cap on robots used; the instance's ``max_active_robots`` is not one: it limits
    robots active at the same time in an episode, which a static plan does not have).

    Timing fields of a dynamic scenario are ignored (:mod:`.problem`), so for those it bounds
    the static relaxation; with ``timed`` (and a horizon) they are not: the time resource and
    the active-time row of :mod:`.timing` make it a bound on every episode's return, not on the
    static problem (it can be below the static optimum). Stopped at ``time_limit``, it returns
    the best Lagrangian bound met (or the trivial bound when no exact pricing finished)."""
    budget = MaxRuntime(time_limit, empty_ok=True)
    p = params or ColgenParams()
    if instance.n == 0 or instance.m == 0:
        return BoundResult(0.0, True, 0.0, 0.0, 0, 0, 0)
    timing = Timing.of(instance) if timed else None
    classes = classes_of(instance, by_arrival=timing is not None)
    time_row = None
    if timing is not None and timing.active_cap is not None:
        robot = {c.index: c.robots[0] for c in classes}
        time_row = (timing.active_cap, lambda r: timing.duration(robot[r.klass], r.tasks))
    deadline = budget.deadline
    try:
        pricer = Pricer(instance, classes, p.ng_size, deadline, p.pricing, timing=timing)
        pool = Pool()
        pool.add(seed_routes(instance, classes, plan, deadline, timing))
    except Interrupted:  # not even set up in time: the trivial bound
        return BoundResult(trivial_bound(instance, classes, timing), False, None, budget.elapsed(), 0, 0, 0)
    node = root([c.count for c in classes])
    res = solve_node(instance, classes, pricer, pool, node, p, deadline, seed=seed, fleet=fleet, time_row=time_row)
    value = min(res.bound, trivial_bound(instance, classes, timing))
    lp_value = res.lp.value if res.lp is not None and res.lp.optimal else None
    return BoundResult(value, res.converged, lp_value, budget.elapsed(), res.rounds, res.exact_rounds, len(pool.routes))
