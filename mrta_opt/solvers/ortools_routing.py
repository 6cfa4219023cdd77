"""OR-Tools routing adapter: the instance as a prize-collecting, multi-depot, open (or closed)
VRP with K capacity dimensions and fixed vehicle costs, solved by guided local search.

Model: one vehicle per robot starting at its own start node; open routes end at one shared
dummy node reached at zero cost (closed routes end at the robot's start); one capacity dimension
per resource; every task a disjunction whose penalty is its reward; the activation cost is the
vehicle's fixed cost. So OR-Tools minimises activation + distance cost + unserved rewards, which
is eq. 4 turned into a minimisation. Money terms are integers scaled by ``scale``
(:mod:`mrta_opt.solvers.scaling`).

Activation costs trap one-task-at-a-time local search: opening an idle robot pays only when
several tasks move at once, and OR-Tools' default operators stall even at the empty plan. So
the search starts from the best (by the float objective) of our own constructive plan (cheapest
insertion that opens a robot with a whole bundle of tasks), OR-Tools' own first solution
(savings by default) and ``initial``; and small instances add OR-Tools' inactive-node and
full-path LNS operators (they help at a dozen tasks, cost quality at fifty), with a short LNS
time limit so that they do not eat the budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from ortools.util.optional_boolean_pb2 import BOOL_TRUE

from mrta_opt.evaluator import IndexRoutes, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers import backend_log
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.routes.insertion import insertion_costs
from mrta_opt.routes.kit import RouteKit, node_distances
from mrta_opt.budget import ORTOOLS_HEADROOM, MaxRuntime
from mrta_opt.solvers.deadline import fallback_plan, finish, lift, lower, model_cap, model_tasks, restrict
from mrta_opt.tolerances import CAPACITY_TOL
from mrta_opt.solvers.scaling import MONEY_SCALE, drop_unprofitable, scale_instance

#: Share of the time limit each constructive start may take at most.
_START_SHARE = 0.1
#: First tasks tried (best single-task gain first) when growing a bundle for an idle robot.
_BUNDLE_SEEDS = 5


@dataclass(frozen=True)
class OrToolsParams:
    """No paper values exist for these; defaults are what measured best here."""

    #: Factor for money and distance terms before rounding to integers.
    scale: float = MONEY_SCALE
    #: An OR-Tools FirstSolutionStrategy name ("NONE": skip). Its plan competes with our own
    #: insertion plan (and ``initial``) as the start of the local search.
    first_solution: str = "SAVINGS"
    #: Also build our own cheapest-insertion plan (opens robots with bundles of tasks).
    insertion_start: bool = True
    #: An OR-Tools LocalSearchMetaheuristic name.
    metaheuristic: str = "GUIDED_LOCAL_SEARCH"
    #: Enable the CP-based inactive-node / full-path LNS operators up to this many tasks.
    lns_max_tasks: int = 12
    #: Time limit of each CP-based LNS sub-search in milliseconds (OR-Tools' default, 100,
    #: spent most of a tiny case's budget on them).
    lns_time_limit_ms: int = 10
    #: Stop after this many solutions (a deterministic budget; None = time limit only).
    solution_limit: int | None = None
    #: Most tasks the model holds; the time limit caps it further
    #: (:func:`mrta_opt.solvers.deadline.model_cap`). Above the cap the model holds the fallback
    #: first plan's tasks and the most promising others; the rest stay unserved.
    max_model_tasks: int = 2000
    #: OR-Tools' own search log (``log_search``) on stderr.
    log: bool = False

    def __post_init__(self) -> None:
        if self.first_solution != "NONE" and not hasattr(routing_enums_pb2.FirstSolutionStrategy, self.first_solution):
            raise ValueError(f"unknown first_solution {self.first_solution!r}")
        if not hasattr(routing_enums_pb2.LocalSearchMetaheuristic, self.metaheuristic):
            raise ValueError(f"unknown metaheuristic {self.metaheuristic!r}")
        if self.solution_limit is not None and self.solution_limit < 1:
            raise ValueError("solution_limit must be >= 1 or None")
        if self.max_model_tasks < 1:
            raise ValueError("max_model_tasks must be >= 1")


class OrToolsSolver:
    name: ClassVar[str] = "ortools"
    description: ClassVar[str] = "OR-Tools routing: prize-collecting multi-depot VRP, guided local search"
    params_type: ClassVar[type[OrToolsParams]] = OrToolsParams
    warm_start: ClassVar[bool] = True
    #: OR-Tools routing has no seed and its search is deterministic, but guided local search
    #: runs until the time limit, so where it stops (and the best plan found by then) depends
    #: on machine speed and load. ``solution_limit`` gives a deterministic budget: with it,
    #: equal runs give equal routes (tested); under a time limit alone they need not.
    deterministic: ClassVar[bool] = False

    def supports(self, instance: Instance, params: OrToolsParams | None = None) -> str | None:
        # Every static instance maps onto the model (arrival/release times are ignored, as for
        # every static solver); there is nothing it cannot represent.
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: OrToolsParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        # ``seed`` is unused: OR-Tools routing has no random seed (see ``deterministic``).
        p = make_params(OrToolsParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        if instance.n == 0 or instance.m == 0:
            trace.offer(normalise_routes(instance, ()))
            return trace.result(info={"status": "empty"})
        fallback = fallback_plan(RouteKit(instance), budget)
        cap = model_cap(time_limit, p.max_model_tasks)
        if instance.n <= cap:
            info = self._solve_model(instance, p, trace, budget, initial)
        else:  # the model holds `cap` tasks (its build alone outran the limit at n = 2 000)
            keep = model_tasks(instance, fallback, cap)
            sub = restrict(instance, keep)
            sub_trace = Trace(sub, start=budget.start)
            if initial is not None:
                trace.offer(normalise_routes(instance, initial))
            info = self._solve_model(
                sub, p, sub_trace, budget, None if initial is None else lower(keep, initial), lower(keep, fallback)
            )
            trace.offer(lift(keep, sub_trace.best_routes))
            info["model_tasks"] = len(keep)
        late = budget.expired() or info["status"] == "ROUTING_FAIL_TIMEOUT"
        if p.solution_limit is None:  # a run bounded by time alone: the fallback competes
            trace.offer(fallback)
        return trace.result(info={**info, **finish(trace, late, fallback)})

    def _solve_model(
        self,
        instance: Instance,
        p: OrToolsParams,
        trace: Trace,
        budget: MaxRuntime,
        initial: IndexRoutes | None,
        extra_start: list[list[int]] | None = None,
    ) -> dict:
        """Build and solve the model of ``instance`` (maybe a capped one), offering plans to
        ``trace``; the ``info`` of the run. ``extra_start``: one more candidate start plan."""
        sc = scale_instance(instance, p.scale)
        n, m = instance.n, instance.m
        start = [n + i for i in range(m)]
        end = start if instance.return_to_start else [n + m] * m
        num_nodes = n + m + (0 if instance.return_to_start else 1)
        manager = pywrapcp.RoutingIndexManager(num_nodes, m, start, end)
        routing = pywrapcp.RoutingModel(manager)

        cost = np.zeros((num_nodes, num_nodes), dtype=np.int64)
        cost[:n, :n] = sc.task_task
        cost[n : n + m, :n] = sc.start_task
        if instance.return_to_start:
            cost[:n, n : n + m] = sc.start_task.T
        # Open routes: every arc into the dummy end is free (zeros already).
        arc = routing.RegisterTransitMatrix(cost.tolist())
        routing.SetArcCostEvaluatorOfAllVehicles(arc)
        for kk in range(instance.k):
            dem = np.zeros(num_nodes, dtype=np.int64)
            dem[:n] = sc.demand[:, kk]
            cb = routing.RegisterUnaryTransitVector(dem.tolist())
            routing.AddDimensionWithVehicleCapacity(cb, 0, [int(c) for c in sc.capacity[:, kk]], True, f"resource{kk}")
        for j in range(n):
            routing.AddDisjunction([manager.NodeToIndex(j)], int(sc.reward[j]))
        for i in range(m):
            routing.SetFixedCostOfVehicle(int(sc.activation[i]), i)

        def read_routes() -> list[list[int]]:
            out = []
            for v in range(m):
                idx, r = routing.NextVar(routing.Start(v)).Value(), []
                while not routing.IsEnd(idx):
                    r.append(manager.IndexToNode(idx))
                    idx = routing.NextVar(idx).Value()
                out.append(r)
            return out

        best_cost = [None]

        def on_solution() -> None:
            c = routing.CostVar().Value()
            if best_cost[0] is None or c < best_cost[0]:
                best_cost[0] = c
                trace.offer(drop_unprofitable(instance, read_routes()))

        routing.AddAtSolutionCallback(on_solution)

        sp = pywrapcp.DefaultRoutingSearchParameters()
        sp.local_search_metaheuristic = getattr(routing_enums_pb2.LocalSearchMetaheuristic, p.metaheuristic)
        if n <= p.lns_max_tasks:
            sp.local_search_operators.use_inactive_lns = BOOL_TRUE
            sp.local_search_operators.use_full_path_lns = BOOL_TRUE
        if p.solution_limit is not None:
            sp.solution_limit = p.solution_limit
        sp.log_search = bool(p.log)
        if p.log:  # the log is absl INFO lines: let them reach stderr
            backend_log.absl_info_to_stderr()
        sp.lns_time_limit.FromMilliseconds(p.lns_time_limit_ms)
        sp.time_limit.FromMilliseconds(max(1, int(budget.time_limit * 1000)))
        routing.CloseModelWithParameters(sp)
        # Candidate starts, best by the float objective: ours, the caller's, OR-Tools' own.
        starts: list[list[list[int]]] = []
        if p.insertion_start:
            starts.append(insertion_routes(instance, sc.demand, sc.capacity, deadline=budget.at(_START_SHARE)))
        if initial is not None and _fits_scaled(sc.demand, sc.capacity, initial):
            starts.append([list(r) for r in initial])
        if extra_start is not None and _fits_scaled(sc.demand, sc.capacity, extra_start):
            starts.append([list(r) for r in extra_start])
        if p.first_solution != "NONE" and time.perf_counter() < budget.at(0.5):
            fp = pywrapcp.DefaultRoutingSearchParameters()
            fp.CopyFrom(sp)
            fp.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, p.first_solution)
            fp.solution_limit = 1
            fp.time_limit.FromMilliseconds(max(1, int(1000 * budget.share(_START_SHARE))))
            first = routing.SolveWithParameters(fp)
            if first is not None:
                starts.append(_routes_from(routing, manager, first, m))
        for plan in starts:
            trace.offer(drop_unprofitable(instance, plan))
        start_plan = max(starts, key=lambda r: objective(instance, r)) if starts else None
        remaining = budget.kept_back(ORTOOLS_HEADROOM).remaining()
        sp.time_limit.FromMilliseconds(max(1, int(remaining * 1000)))
        assignment = None
        if remaining <= 0 or budget.expired():  # the build took the time
            return {"status": "ROUTING_FAIL_TIMEOUT", "scale": sc.scale, "money_error_bound": sc.money_error}
        if start_plan is not None:
            first = routing.ReadAssignmentFromRoutes(start_plan, True)
            if first is not None:
                assignment = routing.SolveFromAssignmentWithParameters(first, sp)
        if assignment is None:
            assignment = routing.SolveWithParameters(sp)
        status = routing.status()
        if assignment is not None:
            trace.offer(drop_unprofitable(instance, _routes_from(routing, manager, assignment, m)))
        return {
            "status": routing_enums_pb2.RoutingSearchStatus.Value.Name(status),
            "scale": sc.scale,
            "money_error_bound": sc.money_error,
        }


def _routes_from(routing, manager, assignment, m: int) -> list[list[int]]:
    out = []
    for v in range(m):
        idx, r = assignment.Value(routing.NextVar(routing.Start(v))), []
        while not routing.IsEnd(idx):
            r.append(manager.IndexToNode(idx))
            idx = assignment.Value(routing.NextVar(idx))
        out.append(r)
    return out


def _fits_scaled(demand: np.ndarray, capacity: np.ndarray, routes: IndexRoutes) -> bool:
    """Whether a (valid, see the runner) plan also fits the integer model's rounded-up demands."""
    return not any(len(r) and np.any(demand[list(r)].sum(0) > capacity[i]) for i, r in enumerate(routes))


# ----------------------------------------------------------------- constructive
def insertion_routes(
    instance: Instance,
    demand: np.ndarray | None = None,
    capacity: np.ndarray | None = None,
    deadline: float | None = None,
) -> list[list[int]]:
    """Cheapest-insertion plan that opens robots with whole bundles of tasks.

    Tasks go, best gain first, into already-open routes (gain = reward - added distance cost).
    When no insertion gains, each idle robot builds its own cheapest-insertion route from the
    unserved tasks and keeps its most valuable prefix; the best such bundle worth more than the
    robot's activation cost is opened. ``demand``/``capacity`` default to the instance's (float)
    ones; pass the integer-scaled ones to get a plan feasible in an integer model. Past
    ``deadline`` (a ``time.perf_counter()`` value) no further robot is opened.
    """
    n, m = instance.n, instance.m
    demand = instance.demand if demand is None else demand
    capacity = instance.capacity + CAPACITY_TOL if capacity is None else capacity
    dc = instance.distance_cost
    # Node ids: tasks 0..n-1, robot starts n..n+m-1, dummy end n+m (open routes).
    c = dc * node_distances(instance)
    reward = instance.reward
    served = np.zeros(n, dtype=bool)
    routes: list[list[int]] = [[] for _ in range(m)]
    load = np.zeros_like(capacity, dtype=float)

    def gains(i: int, route: list[int], free: np.ndarray, used: np.ndarray):
        """Best insertion gain and position of every free task fitting robot i (else -inf)."""
        end = n + i if instance.return_to_start else n + m
        ok = free & np.all(demand + used <= capacity[i], axis=1)
        g = np.full(n, -np.inf)
        pos = np.zeros(n, dtype=int)
        cand = np.flatnonzero(ok)
        if len(cand):
            cost, pos[cand] = insertion_costs(c, [n + i] + route + [end], cand)
            g[cand] = reward[cand] - cost
        return g, pos

    def grow(i: int, first: int) -> tuple[float, list[int]]:
        """Robot i's cheapest-insertion route from ``first`` over unserved tasks: its most
        valuable prefix (value after activation, tasks in route order)."""
        route, order, used = [], [], np.zeros_like(load[i])
        value = -float(instance.activation_cost[i])
        free = ~served
        best_prefix = (0.0, 0)
        j = first
        g, pos = gains(i, route, free, used)
        while True:
            route.insert(int(pos[j]), j)
            order.append(j)
            free[j] = False
            used = used + demand[j]
            value += float(g[j])
            if value > best_prefix[0]:
                best_prefix = (value, len(route))
            g, pos = gains(i, route, free, used)
            j = int(np.argmax(g))
            # The first legs carry the trip's overhead (out and, closed, back), so they may lose
            # money while the bundle as a whole pays; after them, stop at the first loss.
            if g[j] == -np.inf or (not g[j] > 0 and len(route) >= 2):
                break
        # Insertion never reorders earlier tasks, so the route after k insertions is the
        # final route restricted to the first k tasks inserted.
        keep = set(order[: best_prefix[1]])
        return best_prefix[0], [t for t in route if t in keep]

    table = {}  # open robot -> (gain[n], pos[n])
    bundles: dict[int, tuple[float, list[int]]] = {}  # idle robot -> its best bundle
    while True:
        best = (0.0, -1, -1)
        for i, (g, _) in table.items():
            j = int(np.argmax(g))
            if g[j] > best[0] + 1e-12:
                best = (float(g[j]), i, j)
        if best[1] >= 0:
            if deadline is not None and time.perf_counter() > deadline:
                break  # the plan so far is feasible
            _, i, j = best
            routes[i].insert(int(table[i][1][j]), j)
            served[j] = True
            load[i] += demand[j]
            for r in table:
                table[r][0][j] = -np.inf
            table[i] = gains(i, routes[i], ~served, load[i])
            continue
        bundle = (0.0, -1, [])
        for i in range(m):
            if routes[i]:
                continue
            # A robot's best bundle stays valid while none of its tasks is served elsewhere.
            if i not in bundles or served[bundles[i][1]].any():
                if deadline is not None and time.perf_counter() > deadline:
                    continue
                g0, _ = gains(i, [], ~served, np.zeros_like(load[i]))
                firsts = [int(f) for f in np.argsort(-g0)[:_BUNDLE_SEEDS] if g0[f] > -np.inf]
                bundles[i] = max((grow(i, f) for f in firsts), default=(0.0, []), key=lambda b: b[0])
            if bundles[i][0] > bundle[0] + 1e-12:
                bundle = (bundles[i][0], i, bundles[i][1])
        if bundle[1] < 0:
            break
        _, i, tasks = bundle
        routes[i] = tasks
        served[tasks] = True
        load[i] = demand[tasks].sum(0)
        for r in table:
            table[r][0][tasks] = -np.inf
        table[i] = gains(i, routes[i], ~served, load[i])
    return routes
