"""PyVRP adapter: the instance as a prize-collecting, heterogeneous, multi-depot VRP with K load
dimensions and fixed vehicle costs, solved by PyVRP's iterated local search.

Model: one vehicle type per robot (``num_available=1``) starting at a depot at the robot's
position — interchangeable robots (same start, capacity and activation cost) share one type
with ``num_available`` = their number (about 1.3x more iterations on CVRPLIB); open routes end
at one dummy depot that every location reaches at zero distance (closed routes end at the
start depot). Both depots are set for every type (PyVRP would default them to depot 0), and the full
distance matrix is built here, so no edge is left to PyVRP's defaults. Tasks are optional
clients whose prize is the reward; the activation cost is the vehicle type's fixed cost. PyVRP
minimises distance + fixed costs + uncollected prizes, which is eq. 4 turned into a
minimisation. Money terms are integers scaled by ``scale`` (:mod:`mrta_opt.solvers.scaling`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pyvrp import Client, Depot, Location, ProblemData, Route, Solution, VehicleType
from pyvrp.IteratedLocalSearch import IteratedLocalSearchCallbacks, IteratedLocalSearchParams
from pyvrp.PenaltyManager import PenaltyParams
from pyvrp.solve import SolveParams, solve

from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers import backend_log
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.routes.kit import RouteKit
from mrta_opt.budget import PYVRP_HEADROOM, MaxIterations, MaxRuntime, MultipleCriteria, NoImprovement
from mrta_opt.solvers.deadline import fallback_plan, finish, lift, lower, model_cap, model_tasks, restrict
from mrta_opt.solvers.scaling import MONEY_SCALE, ScaledInstance, drop_unprofitable, scale_instance

#: PyVRP's default penalty bounds are per unit of excess load against unscaled distances.
_PENALTY = PenaltyParams()
#: Money terms (legs, rewards, activation costs) up to this size are the range PyVRP's default
#: penalties suit (CVRPLIB's largest, A-n80-k10, is 9302); beyond it the penalties grow in
#: proportion. Without that, money ×1e10 gave penalties too small for PyVRP ever to reach a
#: feasible solution, and the empty plan came back silently.
MONEY_RANGE = 1e4


@dataclass(frozen=True)
class PyVrpParams:
    """No paper values exist for these; the defaults are PyVRP's own where it has one."""

    #: Largest factor for money and distance terms (a smaller power of ten is used when exact).
    scale: float = MONEY_SCALE
    #: Stop after this many iterations (a deterministic budget; None = time limit only).
    max_iterations: int | None = None
    #: Stop after this many iterations without a new best (deterministic; None = never).
    no_improvement: int | None = None
    #: Most tasks the model holds; the time limit caps it further
    #: (:func:`mrta_opt.solvers.deadline.model_cap`). Above the cap the model holds the fallback
    #: first plan's tasks and the most promising others; the rest stay unserved.
    max_model_tasks: int = 2000
    #: PyVRP's own progress display (``solve(display=True)``) on stderr.
    log: bool = False

    def __post_init__(self) -> None:
        for name in ("max_iterations", "no_improvement"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{name} must be a positive integer or None")
        if self.max_model_tasks < 1:
            raise ValueError("max_model_tasks must be >= 1")


class _TraceCallbacks(IteratedLocalSearchCallbacks):
    """Every new PyVRP best is re-scored in float by the evaluator."""

    def __init__(self, instance: Instance, groups: list[list[int]], trace: Trace):
        self.instance, self.groups, self.trace = instance, groups, trace

    def offer(self, sol: Solution) -> None:
        if sol.is_feasible():
            self.trace.offer(drop_unprofitable(self.instance, routes_of(self.instance, self.groups, sol)))

    def on_start(self, ils) -> None:
        self.offer(ils.initial_solution)

    def on_best(self, best: Solution) -> None:
        self.offer(best)


def money_factor(instance: Instance) -> float:
    """How far the instance's largest money term lies beyond :data:`MONEY_RANGE` (at least 1)."""
    legs = max(float(instance.robot_task_dist.max(initial=0.0)), float(instance.task_task_dist.max(initial=0.0)))
    biggest = max(
        float(instance.reward.max(initial=0.0)),
        float(instance.activation_cost.max(initial=0.0)),
        instance.distance_cost * legs,
    )
    return max(1.0, biggest / MONEY_RANGE)


def robot_groups(instance: Instance, sc: ScaledInstance) -> list[list[int]]:
    """Robots that are interchangeable in the integer model (same start, capacity, activation),
    in first-index order. Each group becomes one vehicle type: PyVRP ran about 1.3x more
    iterations per second on CVRPLIB's k identical trucks as one type than as k types."""
    groups: dict[tuple, list[int]] = {}
    for i in range(instance.m):
        key = (tuple(instance.robot_pos[i]), tuple(sc.capacity[i]), int(sc.activation[i]), tuple(sc.start_task[i]))
        groups.setdefault(key, []).append(i)
    return list(groups.values())


def routes_of(instance: Instance, groups: list[list[int]], sol: Solution) -> list[list[int]]:
    """Index routes (one per robot) of a PyVRP solution of :func:`problem_data`'s model."""
    out: list[list[int]] = [[] for _ in range(instance.m)]
    used = [0] * len(groups)
    for route in sol.routes():
        g = route.vehicle_type()
        out[groups[g][used[g]]] = [act.idx for act in route if act.is_client()]
        used[g] += 1
    return out


def problem_data(instance: Instance, scale: float = MONEY_SCALE):
    """PyVRP ProblemData of ``instance``, its :class:`ScaledInstance` and the robot groups
    (vehicle type ``g`` = robots ``groups[g]``).

    Locations: one start per group ``0..G-1``, the dummy end ``G`` (open routes only), then tasks.
    """
    sc = scale_instance(instance, scale)
    groups = robot_groups(instance, sc)
    n, G = instance.n, len(groups)
    first = [g[0] for g in groups]
    closed = instance.return_to_start
    nd = G if closed else G + 1
    locs = [Location(float(x), float(y)) for x, y in instance.robot_pos[first]]
    if not closed:
        locs.append(Location(0.0, 0.0, name="end"))
    locs += [Location(float(x), float(y)) for x, y in instance.task_pos]
    size = nd + n
    dist = np.zeros((size, size), dtype=np.int64)
    dist[nd:, nd:] = sc.task_task
    dist[:G, nd:] = sc.start_task[first]
    dist[nd:, :G] = sc.start_task[first].T  # the return leg (only closed routes use it)
    dist[:G, :G] = 0  # start -> start: never travelled (each vehicle type has its own start)
    if not closed:
        # Every arc into the dummy end is free; leaving it never happens, so make it dear.
        dist[:, G] = 0
        dist[G, :] = max(int(dist.max()), 1) * 10
        dist[G, G] = 0
    depots = [Depot(location=g) for g in range(nd)]
    clients = [
        Client(location=nd + j, delivery=[int(x) for x in sc.demand[j]], prize=int(sc.reward[j]), required=False)
        for j in range(n)
    ]
    vehicles = [
        VehicleType(
            num_available=len(members),
            capacity=[int(x) for x in sc.capacity[members[0]]],
            start_depot=g,
            end_depot=g if closed else G,
            fixed_cost=int(sc.activation[members[0]]),
        )
        for g, members in enumerate(groups)
    ]
    data = ProblemData(locs, clients, depots, vehicles, [dist], [np.zeros_like(dist)])
    return data, sc, groups


class PyVrpSolver:
    name: ClassVar[str] = "pyvrp"
    description: ClassVar[str] = "PyVRP iterated local search: prize-collecting multi-depot VRP"
    params_type: ClassVar[type[PyVrpParams]] = PyVrpParams
    warm_start: ClassVar[bool] = True
    #: Same seed, same search trajectory; but at the defaults it stops only at the time limit,
    #: where it stops depends on machine speed, so ``max_iterations`` (or ``no_improvement``)
    #: is the budget that makes equal runs bit-identical (tested).
    deterministic: ClassVar[bool] = False

    def supports(self, instance: Instance, params: PyVrpParams | None = None) -> str | None:
        # Every static instance maps onto the model (arrival/release times are ignored, as for
        # every static solver); there is nothing it cannot represent.
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: PyVrpParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p = make_params(PyVrpParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        if instance.n == 0 or instance.m == 0:
            trace.offer(normalise_routes(instance, ()))
            return trace.result(info={"status": "empty"})
        fallback = fallback_plan(RouteKit(instance), budget)
        cap = model_cap(time_limit, p.max_model_tasks)
        if instance.n <= cap:
            info = self._solve_model(instance, p, trace, budget, seed, initial)
        else:  # the model holds `cap` tasks (its build alone outran the limit at n = 2 000)
            keep = model_tasks(instance, fallback, cap)
            sub = restrict(instance, keep)
            sub_trace = Trace(sub, start=budget.start)
            start = normalise_routes(instance, initial if initial is not None else fallback)
            trace.offer(start)
            info = self._solve_model(sub, p, sub_trace, budget, seed, lower(keep, start))
            trace.offer(lift(keep, sub_trace.best_routes))
            info["model_tasks"] = len(keep)
        late = budget.expired() or info["iterations"] == 0
        if p.max_iterations is None and p.no_improvement is None:  # bounded by time alone
            trace.offer(fallback)
        return trace.result(info={**info, **finish(trace, late, fallback)})

    def _solve_model(
        self,
        instance: Instance,
        p: PyVrpParams,
        trace: Trace,
        budget: MaxRuntime,
        seed: int,
        initial: IndexRoutes | None,
    ) -> dict:
        """Build and solve the model of ``instance`` (maybe a capped one), offering plans to
        ``trace``; the ``info`` of the run."""
        data, sc, groups = problem_data(instance, p.scale)
        init = None
        if initial is not None:
            init = _pyvrp_solution(instance, data, groups, initial)
        # PyVRP calls the stop once per iteration with its best cost so far
        stop = MultipleCriteria(
            [budget.kept_back(PYVRP_HEADROOM)]
            + ([] if p.max_iterations is None else [MaxIterations(p.max_iterations)])
            + ([] if p.no_improvement is None else [NoImprovement(p.no_improvement)])
        )
        # Keep PyVRP's load penalties in proportion to the scaled distances.
        f = sc.scale * money_factor(instance)
        penalty = PenaltyParams(min_penalty=_PENALTY.min_penalty * f, max_penalty=_PENALTY.max_penalty * f)
        sp = SolveParams(
            ils=IteratedLocalSearchParams(callbacks=_TraceCallbacks(instance, groups, trace)), penalty=penalty
        )
        with backend_log.logger_to_stderr("pyvrp.ProgressPrinter", p.log):
            res = solve(
                data,
                stop,
                seed=int(seed) % (2**32),
                collect_stats=False,
                display=p.log,
                params=sp,
                initial_solution=init,
            )
        if res.best.is_feasible():
            trace.offer(drop_unprofitable(instance, routes_of(instance, groups, res.best)))
        return {
            "iterations": res.num_iterations,
            "scale": sc.scale,
            "penalty_factor": f,
            "pyvrp_feasible": bool(res.best.is_feasible()),
            "money_error_bound": sc.money_error,
            "pyvrp_cost": int(res.best.distance_cost() + res.best.fixed_vehicle_cost() + res.best.uncollected_prizes()),
        }


def _pyvrp_solution(instance: Instance, data: ProblemData, groups: list[list[int]], routes: IndexRoutes) -> Solution:
    plan = normalise_routes(instance, routes)  # a valid plan: checked by the runner
    type_of = {i: g for g, members in enumerate(groups) for i in members}
    return Solution(data, [Route(data, list(r), type_of[i]) for i, r in enumerate(plan) if r])
