"""``bnp``: certified exact branch-and-price over routes (HiGHS master, labelling pricing).

The set-packing model of :mod:`mrta_opt.solvers.milp` (one column per route of a class
of identical robots, each task at most once, at most |class| routes per class), with the
columns priced by :mod:`.cg` instead of enumerated, so it reaches instances whose task sets
cannot be listed. Nodes are taken best bound first; each node's bound is its column
generation's Lagrangian bound (valid even when a node is cut short), branching as in
:mod:`.branching`. Incumbents: the warm start, ``greedy`` and, given time, ``pyvrp``
(iteration budget, so runs repeat), integral node LPs, and a MIP over every elementary
column generated so far (at the root, then every ``mip_every`` nodes). The branching candidate
is chosen by strong branching on the restricted master (LP of each child over the columns at
hand, no pricing; the largest product of the two losses). A node whose bound is within
``max(abs_gap, rel_gap·|incumbent|)`` of the incumbent is not explored further (nor is any
node once the best open bound is); its bound still counts: the reported ``bound`` is the
largest bound of every node left unexplored (open, unresolved or closed by the gap), never
the incumbent, and the run is optimal only when that bound equals the incumbent within the
project's tolerance (:func:`mrta_opt.tolerances.proven`), so a loose gap stops the search
early without claiming a proof. At the time limit it returns the incumbent, that bound and
the gap (``info``).

Subset-row cuts (``cut_rounds`` > 0; :mod:`.cuts`, limited memory): at the root, after the
column generation converged on a fractional LP, up to ``cut_rounds`` rounds of separation
(at most ``cuts_per_round`` violated 3-row cuts each, :data:`.cuts.MAX_CUTS` in all) and column
generation again; the cuts stay in every node's master (they are valid for every plan). The
root bound is the smallest bound met, with or without them.

Ignored like the evaluator ignores them (a dynamic scenario is solved as its static
relaxation): arrival/release/service times, speed, horizon, ``max_active_robots``.
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from mrta_opt.budget import MaxRuntime
from mrta_opt.evaluator import IndexRoutes, evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.solvers.colgen import completion, ng
from mrta_opt.solvers.colgen.branching import candidates, root
from mrta_opt.solvers.colgen.cg import ColgenParams, NodeResult, Pool, big_m, seed_routes, solve_node, trivial_bound
from mrta_opt.solvers.colgen.cuts import MAX_CUTS, SubsetRow, separate
from mrta_opt.budget.interrupt import Interrupted
from mrta_opt.solvers.colgen.master import Master, pack
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of, plan_of
from mrta_opt.tolerances import proven


@dataclass(frozen=True)
class BnpParams(ColgenParams):
    #: Relative / absolute gap at which a node (and the search, once every open node) is closed
    #: without exploring it. Above the project's "equal objectives" tolerance (1e-6 relative) the
    #: search stops early with its proven bound and ``optimal`` false.
    rel_gap: float = 1e-7
    abs_gap: float = 1e-6
    #: Run PyVRP for a warm start when the time limit gives it at least ``pyvrp_min_s``.
    pyvrp: bool = True
    #: PyVRP's iteration budget (deterministic; same seed, same warm start).
    pyvrp_iterations: int = 2000
    #: PyVRP's wall-clock cap: this share of the time limit.
    pyvrp_share: float = 0.05
    #: Seconds that share must reach for PyVRP to run at all.
    pyvrp_min_s: float = 0.5
    #: MIP over the generated columns: after the root, then every this many nodes.
    mip_every: int = 20
    #: Share of the remaining time one such MIP may use.
    mip_share: float = 0.1
    #: Strong branching: candidates per kind of branching (1 = the most fractional, no strong branching).
    strong_candidates: int = 4
    #: supports() refuses more tasks than this.
    max_tasks: int = 200
    #: supports() also refuses when the pricing's tables (ng transitions, one class's completion
    #: DP) would need more than this many MiB (they grow as n² · 2^ng_size and n · q_max · K).
    max_table_mib: float = 1024.0
    #: Rounds of subset-row cut separation at the root (0: no cuts).
    cut_rounds: int = 0
    #: Violated subset-row cuts added per round at most.
    cuts_per_round: int = 16

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cut_rounds < 0 or self.cuts_per_round < 1:
            raise ValueError("cut_rounds must be >= 0 and cuts_per_round >= 1")
        if not (0 <= self.rel_gap < 1 and self.abs_gap >= 0):
            raise ValueError("gaps must be >= 0 (relative < 1)")
        if not self.max_table_mib > 0:
            raise ValueError("max_table_mib must be > 0")
        if min(self.pyvrp_iterations, self.mip_every, self.max_tasks, self.strong_candidates) < 1:
            raise ValueError("pyvrp_iterations, mip_every, strong_candidates and max_tasks must be >= 1")
        if not (0 <= self.pyvrp_share < 1 and 0 < self.mip_share <= 1):
            raise ValueError("pyvrp_share must be in [0, 1), mip_share in (0, 1]")


def _integral(instance: Instance) -> bool:
    """Whether every plan's value is an integer (integer rewards, activation costs, distance
    cost and legs, e.g. CVRPLIB imports with nint distances)."""
    isint = lambda a: bool(np.all(np.asarray(a) == np.round(a)))  # noqa: E731
    return (
        isint(instance.reward)
        and isint(instance.activation_cost)
        and isint(instance.distance_cost)
        and isint(instance.robot_task_dist)
        and isint(instance.task_task_dist)
    )


class BnpSolver:
    name: ClassVar[str] = "bnp"
    description: ClassVar[str] = (
        "certified exact branch-and-price on HiGHS: route columns per robot class priced by ng-route labelling"
    )
    params_type: ClassVar[type] = BnpParams
    warm_start: ClassVar[bool] = True
    #: Same seed, same search; a wall-clock stop before the proof depends on machine speed.
    deterministic: ClassVar[bool] = False

    def supports(self, instance: Instance, params: BnpParams | None = None) -> str | None:
        p = params or BnpParams()
        if instance.n > p.max_tasks:
            return f"bnp is limited to n <= {p.max_tasks} tasks (got n = {instance.n}; params.max_tasks)"
        n = instance.n
        ng_mib = ng.table_bytes(n, p.ng_size) / 2**20
        dp_mib = (
            max((completion.table_bytes(n, instance.k, c.max_tasks) for c in classes_of(instance)), default=0) / 2**20
        )
        if ng_mib + dp_mib > p.max_table_mib:
            return (
                f"bnp's pricing tables would need about {ng_mib + dp_mib:.0f} MiB for n = {n} (ng "
                f"transitions {ng_mib:.0f} MiB, completion DP {dp_mib:.0f} MiB), above params.max_table_mib "
                f"= {p.max_table_mib:g}"
            )
        return None

    def solve(
        self, instance: Instance, *, time_limit: float, seed: int, params=None, initial: IndexRoutes | None = None
    ) -> SolveResult:
        budget = MaxRuntime(time_limit)
        p = make_params(BnpParams, params)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        n, m = instance.n, instance.m
        if n == 0 or m == 0:
            trace.offer(normalise_routes(instance, ()), 0.0)
            return trace.result(optimal=True, bound=0.0, info={"status": "trivial", "nodes": 0})
        self._incumbents(instance, p, trace, budget, seed, initial)
        trace.offer(normalise_routes(instance, ()), 0.0)  # idle robots: worth 0, if nothing was better
        classes = classes_of(instance)
        counts = [c.count for c in classes]
        try:
            pricer = Pricer(instance, classes, p.ng_size, deadline, p.pricing)
            pool = Pool()
            pool.add(seed_routes(instance, classes, trace.best_routes, deadline))
        except Interrupted:  # not set up in time: the incumbent and the trivial bound
            bound = max(trivial_bound(instance, classes), trace.best_value)
            return trace.result(
                optimal=proven(bound, trace.best_value),
                bound=bound,
                info={
                    "status": "time limit",
                    "nodes": 0,
                    "open_nodes": 1,
                    "columns": 0,
                    "root_bound": None,
                    "root_seconds": None,
                    "gap": (bound - trace.best_value) / max(abs(trace.best_value), 1e-9),
                },
            )
        tol = lambda: max(p.abs_gap, p.rel_gap * abs(trace.best_value))  # noqa: E731
        integral = _integral(instance)
        # with integral plan values a bound rounds down, and a node is done once it cannot hold a
        # plan one unit better than the incumbent
        cap = (lambda b: float(np.floor(b + 1e-9 * max(1.0, abs(b))))) if integral else (lambda b: b)  # noqa: E731
        prune_at = lambda: trace.best_value + (1.0 - 1e-6 if integral else tol())  # noqa: E731
        heap: list = []
        tick = 0
        heapq.heappush(heap, (-np.inf, tick, root(counts)))
        unresolved: list[float] = []
        gap_closed: list[float] = []  # bounds of nodes closed by the gap tolerance (maybe above the incumbent)
        nodes, root_bound, root_time, last_mip = 0, None, None, -1
        status = "optimal"
        cuts: list[SubsetRow] = []
        cut_info: dict[str, float | None] = {"cuts": 0, "cut_rounds": 0, "root_bound_before_cuts": None}
        while heap:
            if budget.expired():
                status = "time limit"
                break
            _, _, node = heapq.heappop(heap)
            if node.bound <= trace.best_value + tol():
                # best bound first: every open node is at most this; their bounds stay in the bound
                gap_closed.append(node.bound)
                break
            res = solve_node(
                instance, classes, pricer, pool, node, p, deadline, prune_at=prune_at(), seed=seed, cuts=cuts
            )
            if nodes == 0 and p.cut_rounds:
                cut_info["root_bound_before_cuts"] = min(res.bound, trivial_bound(instance, classes))
                res = self.root_cuts(
                    instance, classes, pricer, pool, node, p, deadline, prune_at, seed, res, cuts, cut_info
                )
            res.bound = cap(res.bound)
            nodes += 1
            if root_bound is None:
                root_bound, root_time = min(res.bound, trivial_bound(instance, classes)), trace.elapsed()
            if res.stopped in ("deadline", "lp"):
                tick += 1
                heapq.heappush(heap, (-res.bound, tick, replace(node, bound=res.bound)))
                status = "time limit"
                break
            if res.stopped == "labels":
                unresolved.append(res.bound)
                status = "label limit"
                continue
            if res.bound <= trace.best_value + tol():
                gap_closed.append(res.bound)
                continue
            lp = res.lp
            if lp is None:  # no LP solved (cannot happen once a node is not stopped): keep its bound
                unresolved.append(res.bound)
                continue
            chosen = [r for r, v in zip(res.master.routes, lp.x) if v > 0.5]
            if (
                res.converged
                and lp.artificial <= 1e-9
                and np.all(np.abs(lp.x - np.round(lp.x)) <= 1e-6)
                and all(r.elementary for r in chosen)
            ):
                trace.offer(plan_of(instance, classes, chosen))  # the node's optimum
                continue
            if res.converged and (nodes == 1 or nodes - last_mip >= p.mip_every):
                last_mip = nodes
                self._mip(instance, classes, pool, counts, p, trace, budget, seed)
                if res.bound <= trace.best_value + tol():
                    gap_closed.append(res.bound)
                    continue
            cands = (
                candidates(node, res.master.routes, lp.x, n, res.bound, p.strong_candidates) if res.converged else []
            )
            kids = self._strong(instance, pool, cands, lp.value, seed, budget, cuts) if cands else None
            if kids is None:
                unresolved.append(res.bound)
                status = "unresolved node"
                continue
            for kid in kids:
                tick += 1
                heapq.heappush(heap, (-kid.bound, tick, kid))
        open_bounds = [-b for b, _, _ in heap] + unresolved
        best = trace.best_value
        left = open_bounds + gap_closed  # every node not explored to the end
        bound = max([best, *left]) if left else best
        bound = min(bound, trivial_bound(instance, classes)) if left else bound
        bound = max(cap(bound), best)
        optimal = proven(bound, best)
        if not optimal and status == "optimal":
            status = "gap limit"  # closed by rel_gap / abs_gap above the proof tolerance
        gap = (bound - best) / max(abs(best), 1e-9) if bound > best else 0.0
        return trace.result(
            optimal=optimal,
            bound=float(bound),
            info={
                "status": "optimal" if optimal else status,
                "nodes": nodes,
                "open_nodes": len(open_bounds),
                "columns": len(pool.routes),
                "root_bound": root_bound,
                "root_seconds": root_time,
                "gap": gap,
                **(cut_info if p.cut_rounds else {}),
            },
        )

    @staticmethod
    def root_cuts(
        instance,
        classes,
        pricer,
        pool: Pool,
        node,
        p: BnpParams,
        deadline: float,
        prune_at,
        seed: int,
        res: NodeResult,
        cuts: list[SubsetRow],
        info: dict,
    ) -> NodeResult:
        """Separate subset-row cuts at the converged root LP and price again, round after round
        (``cuts`` grows in place). The result keeps the smallest bound met."""
        for _ in range(p.cut_rounds):
            if not res.converged or res.lp is None or time.perf_counter() > deadline:
                break
            room = min(p.cuts_per_round, MAX_CUTS - len(cuts))
            if room <= 0 or np.all(np.abs(res.lp.x - np.round(res.lp.x)) <= 1e-6):
                break
            new = separate([r.tasks for r in res.master.routes], res.lp.x, instance.n, max_cuts=room, known=cuts)
            if not new:
                break
            cuts.extend(new)
            info["cuts"], info["cut_rounds"] = len(cuts), info["cut_rounds"] + 1
            nxt = solve_node(
                instance, classes, pricer, pool, node, p, deadline, prune_at=prune_at(), seed=seed, cuts=cuts
            )
            nxt.bound = min(nxt.bound, res.bound)  # (both bound the root)
            res = nxt
        return res

    @staticmethod
    def _incumbents(instance, p: BnpParams, trace: Trace, budget: MaxRuntime, seed: int, initial) -> None:
        from mrta_opt.solvers.greedy import GreedySolver

        if initial is not None:
            init = normalise_routes(instance, initial)
            if evaluate_indices(instance, init).feasible:
                trace.offer(init)
        res = GreedySolver().solve(
            instance, time_limit=max(0.01, budget.child(0.25).time_limit), seed=seed, initial=trace.best_routes
        )
        if evaluate_indices(instance, res.routes).feasible:
            trace.offer(normalise_routes(instance, res.routes))
        share = budget.child(p.pyvrp_share).time_limit
        if p.pyvrp and share >= p.pyvrp_min_s:
            from mrta_opt.solvers.pyvrp_solver import PyVrpSolver

            from mrta_opt.solvers.pyvrp_solver import PyVrpParams

            res = PyVrpSolver().solve(
                instance,
                time_limit=share,
                seed=seed,
                params=PyVrpParams(max_iterations=p.pyvrp_iterations),
                initial=trace.best_routes,
            )
            if evaluate_indices(instance, res.routes).feasible:
                trace.offer(normalise_routes(instance, res.routes))

    @staticmethod
    def _strong(instance, pool: Pool, cands, lp_value: float, seed: int, budget: MaxRuntime, cuts=()):
        """The candidate whose two children lose most LP value over the columns at hand
        (product of the losses): strong branching without pricing."""
        if len(cands) == 1 or budget.expired():
            return cands[0]
        n, big = instance.n, big_m(instance)
        eps = 1e-6 * max(1.0, abs(lp_value))
        best, pick = -1.0, cands[0]
        for pair in cands:
            loss = []
            for kid in pair:
                m = Master(n, list(kid.class_hi), list(kid.class_lo), None, list(kid.rows), big, seed, cuts=cuts)
                m.add([r for r in pool.routes if kid.allows(r, n)])
                sol = m.solve(max(0.01, budget.remaining()))
                loss.append(max(lp_value - sol.value, eps) if sol.optimal else eps)
            if loss[0] * loss[1] > best:
                best, pick = loss[0] * loss[1], pair
        return pick

    @staticmethod
    def _mip(instance, classes, pool: Pool, counts, p: BnpParams, trace: Trace, budget: MaxRuntime, seed: int) -> None:
        left = budget.remaining()
        if left <= 0.05:
            return
        cls_of = {i: c.index for c in classes for i in c.robots}
        index = {(r.klass, r.tasks): q for q, r in enumerate(pool.routes)}
        found = [index.get((cls_of[i], tuple(r))) for i, r in enumerate(trace.best_routes) if r]
        known = [q for q in found if q is not None]
        start = known if len(known) == len(found) else None  # the incumbent, when all its routes are columns
        chosen, value, _ = pack(pool.routes, instance.n, counts, None, p.mip_share * left, start=start, seed=seed)
        if chosen and value > trace.best_value:
            trace.offer(plan_of(instance, classes, [pool.routes[q] for q in chosen]))
