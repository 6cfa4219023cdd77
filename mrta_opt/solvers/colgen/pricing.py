"""Pricing: the reduced-profit data of each robot class under master duals and a node's branches.

For multipliers y (task rows π, fleet row μ, branching rows), a route of class c is worth
``value − y·column``: each visit of task j earns ``r_j − π_j`` (minus the duals of
"class c visits j" rows), each leg costs ``distance_cost · d`` (plus the duals of "class c
uses this arc" rows), and the route pays its activation cost and μ once. Those are exactly
the arc profits the labelling algorithm (:mod:`.labels`) maximises; tasks and arcs a node
forbids get −inf. Distances are the instance's own (``robot_task_dist``/``task_task_dist``,
rounding included), and the end term is the return leg only when ``return_to_start``.

With ``timing`` (:mod:`.timing`, the time-aware episode bound) the labelling also carries the
time resource, and the dual μ of the master's active-time row costs μ·(travel + service time)
per move; the duals of subset-row cuts (:mod:`.cuts`) go to the labelling with the cuts' tables.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.completion import Completion
from mrta_opt.solvers.colgen.cuts import CutTables
from mrta_opt.budget.interrupt import Interrupted
from mrta_opt.solvers.colgen.labels import BACKENDS, SearchResult, search, usable_backend
from mrta_opt.solvers.colgen.master import Master
from mrta_opt.solvers.colgen.ng import ng_tables
from mrta_opt.solvers.colgen.problem import RobotClass, Route, make_route
from mrta_opt.solvers.colgen.timing import ClassTiming, Timing


@dataclass(frozen=True)
class ClassPricing:
    start: np.ndarray
    arc: np.ndarray
    end: np.ndarray
    allowed: np.ndarray
    timing: ClassTiming | None = None
    cuts: CutTables | None = None


@dataclass(frozen=True)
class PricingOutcome:
    routes: list[Route]  # improving routes (reduced cost above the class row's dual)
    upper: np.ndarray | None  # [C] bounds on each class's best reduced profit (exact, all classes)
    best: np.ndarray  # [C] best reduced profit found
    labels: int


class Pricer:
    def __init__(
        self,
        instance: Instance,
        classes: list[RobotClass],
        ng_size: int,
        deadline: float = float("inf"),
        backend: str = "numpy",
        timing: Timing | None = None,
    ):
        """Raises :class:`~mrta_opt.budget.interrupt.Interrupted` when the ng tables are not built by ``deadline``.
        ``backend``: the labelling's implementation (:data:`.labels.BACKENDS`; same columns).
        ``timing``: the time resource of each class (its robots share one arrival time)."""
        if backend not in BACKENDS:
            raise ValueError(f"pricing backend must be one of {BACKENDS}")
        self.backend = usable_backend(backend, deadline)
        self.instance = instance
        self.classes = classes
        self.n = instance.n
        self.ng = ng_tables(instance.task_task_dist, ng_size, deadline)
        dc = instance.distance_cost
        self.leg = dc * instance.task_task_dist
        np.fill_diagonal(self.leg, np.inf)
        self.cost = np.zeros(len(classes))  # labels of each class's last exact search
        self.timing = timing
        self.class_timing = (
            [timing.for_class(c.robots[0]) for c in classes] if timing is not None else [None] * len(classes)
        )

    def data(self, cls: RobotClass, y: np.ndarray, master: Master, node) -> ClassPricing:
        inst, n, c = self.instance, self.n, cls.index
        dc = inst.distance_cost
        prize = inst.reward - y[:n]
        allowed = cls.fits.copy()
        arc_dual: dict[tuple[int, int], float] = {}
        for q, row in enumerate(master.rows):
            if row.klass != c:
                continue
            yq = float(y[master.extra0 + q])
            if row.kind == "task":
                prize = prize.copy()
                prize[row.a] -= yq
            else:
                arc_dual[row.a, row.b] = arc_dual.get((row.a, row.b), 0.0) + yq
        for cc, j in node.forbid_task:
            if cc == c:
                allowed[j] = False
        const = -cls.activation - (float(y[master.fleet_row]) if master.fleet_row is not None else 0.0)
        arc = prize[None, :] - self.leg
        start = const + prize - dc * cls.start_dist
        end = -dc * cls.start_dist if inst.return_to_start else np.zeros(n)
        src, snk = n, n + 1
        for (a, b), v in arc_dual.items():
            if a == src:
                start[b] -= v
            elif b == snk:
                end[a] -= v
            else:
                arc[a, b] -= v
        for cc, a, b in node.forbid_arc:
            if cc != c:
                continue
            if a == src:
                start[b] = -np.inf
            elif b == snk:
                end[a] = -np.inf
            else:
                arc[a, b] = -np.inf
        mu = float(y[master.time_row]) if master.time_row is not None else 0.0
        if mu != 0.0 and self.timing is not None:  # the active-time row: μ per unit of travel and service
            tim = self.timing
            arc = arc - mu * (tim.leg + tim.service[None, :])
            start = start - mu * (tim.start_leg[cls.robots[0]] + tim.service)
        arc[:, ~allowed] = -np.inf
        start = np.where(allowed, start, -np.inf)
        cuts = CutTables.of(master.cuts, y[master.cut0 : master.cut0 + len(master.cuts)], n) if master.cuts else None
        return ClassPricing(start, arc, end, allowed, self.class_timing[c], cuts)

    def price(
        self,
        y: np.ndarray,
        master: Master,
        node,
        *,
        exact: bool,
        beam: int | None,
        max_columns: int,
        deadline: float,
        max_labels: int,
        use_completion: bool = True,
        tol: float = 1e-9,
    ) -> PricingOutcome | None:
        """Price every class (cheapest, by labels last time, first: a deadline then cuts the
        dearest); None if an exact search was stopped (deadline or label limit): an exact round
        proves its bound only when every class finished. A heuristic round stopped by the
        deadline returns the routes found so far."""
        inst = self.instance
        sigma = y[self.n : self.n + len(self.classes)]
        routes: list[Route] = []
        upper = np.zeros(len(self.classes))
        best = np.full(len(self.classes), -np.inf)
        labels = 0
        for cls in sorted(self.classes, key=lambda c: (self.cost[c.index], c.index)):
            c = cls.index
            if node.class_hi[c] == 0:  # then class_lo[c] == 0 too: the class contributes nothing
                continue
            if time.perf_counter() > deadline:
                if exact:
                    return None
                break
            d = self.data(cls, y, master, node)
            floor = min(0.0, float(sigma[c]))
            collect = float(sigma[c]) + tol * (1.0 + abs(float(sigma[c])))
            try:
                comp = (
                    Completion(
                        d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks, deadline, self.backend
                    )
                    if use_completion
                    else None
                )
            except Interrupted:
                if exact:
                    return None
                break
            res: SearchResult = search(
                d.start,
                d.arc,
                d.end,
                d.allowed,
                inst.demand,
                cls.capacity,
                cls.max_tasks,
                self.ng,
                comp,
                floor=floor if exact else collect,
                collect_above=collect,
                max_columns=max_columns,
                beam=None if exact else beam,
                deadline=deadline,
                max_labels=max_labels,
                backend=self.backend,
                timing=d.timing,
                cuts=d.cuts,
            )
            labels += res.labels
            if exact:
                self.cost[c] = res.labels
            if exact and res.upper is None:
                return None
            upper[c] = res.upper if exact else np.nan
            best[c] = res.best
            for tasks, _ in res.routes:
                routes.append(make_route(inst, cls, tasks))
        return PricingOutcome(routes, upper if exact else None, best, labels)
