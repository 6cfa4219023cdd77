"""Greedy cheapest-insertion baseline, then the shared local search.

Each step takes the most valuable of two kinds of move over the unserved tasks:

- a single insertion of a task into an active (non-empty) route at its cheapest position,
  worth ``reward - distance_cost * added length``;
- opening an idle robot with a *seed bundle*: the route grown from nothing by repeatedly adding
  the unserved task of best marginal value (the best prefix of that growth, so a chain of
  tasks that pays only as a whole counts; see ``mrta_opt.routes.grow``), worth its total
  value (activation cost included). A bundle is compared with single insertions by its value
  per task, so activation costs do not block opening robots, and yet a good insertion into a
  running route is preferred to a thin new one.

The step is applied if it is worth more than 0 (ties: lower task, robot and position index);
construction stops when none is. Starting from ``initial`` (warm start) it only adds to that
plan. Insertion costs are cached per (robot, task) until the robot's route changes, and a
bundle stays valid until one of the tasks its growth picked is taken (the growth cannot change
otherwise), which keeps a step O(n·L).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar

from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.deadline import fallback_plan, finish
from mrta_opt.routes.grow import grow_route
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.search.driver import LocalSearch
from mrta_opt.tolerances import EPS


@dataclass(frozen=True)
class GreedyParams:
    #: Polish the constructed plan with the shared local search.
    local_search: bool = True
    #: Allow opening idle robots with seed bundles (off: single insertions only).
    bundles: bool = True


def greedy_construct(
    kit: RouteKit, routes: IndexRoutes, *, bundles: bool = True, deadline: float = float("inf")
) -> list[list[int]]:
    """The construction described in the module docstring."""
    m = kit.m
    routes = [list(r) for r in routes] + [[] for _ in range(m - len(routes))]
    loads = [kit.load(r) for r in routes]
    served = {j for r in routes for j in r}
    unserved = set(range(kit.n)) - served
    ins_cache: list[dict[int, tuple[float, int]]] = [{} for _ in range(m)]
    bundle_cache: dict[int, tuple[list[int], float, set[int]]] = {}
    while unserved and time.perf_counter() < deadline:
        best_rate = EPS
        move: tuple[Any, ...] | None = None
        todo = sorted(unserved)
        for i in range(m):
            if not routes[i]:
                continue
            if time.perf_counter() >= deadline:
                return routes  # a step cut short: the plan so far (feasible) stands
            cache = ins_cache[i]
            for j in todo:
                if not kit.fits_with(i, loads[i], j):
                    continue
                hit = cache.get(j)
                if hit is None:
                    hit = cache[j] = kit.best_insertion(i, routes[i], j)
                g = kit.reward[j] - kit.dc * hit[0]
                if g > best_rate:
                    best_rate, move = g, ("insert", i, j, hit[1])
        if bundles:
            for i in range(m):
                if routes[i]:
                    continue
                b = bundle_cache.get(i)
                if b is None:
                    if time.perf_counter() >= deadline:
                        return routes
                    explored: list[int] = []
                    route, gain, _ = grow_route(kit, i, [], unserved, on_pick=explored.append, deadline=deadline)
                    if time.perf_counter() >= deadline:
                        return routes  # that growth may be cut short: neither cache nor apply it
                    b = bundle_cache[i] = (route, gain - kit.act[i], set(explored))
                route, value, picked = b
                if route and value > EPS and value / len(route) > best_rate:
                    best_rate, move = value / len(route), ("open", i, route)
        if move is None:
            break
        if move[0] == "insert":
            _, i, j, pos = move
            routes[i].insert(pos, j)
            taken = {j}
        else:
            _, i, route = move
            routes[i] = list(route)
            taken = set(route)
        loads[i] = kit.load(routes[i])
        ins_cache[i].clear()
        unserved -= taken
        # A bundle depends on the unserved tasks only through those its growth picked.
        bundle_cache.pop(i, None)
        for r, (_, _, seen) in list(bundle_cache.items()):
            if seen & taken:
                del bundle_cache[r]
    return routes


def greedy_plan(instance: Instance, deadline: float) -> list[list[int]]:
    """The greedy solver's plan at default params, stopped at ``deadline`` (a
    ``time.perf_counter()`` value): the incumbent the exact solvers start from, so they never
    return less than greedy. Deterministic whenever the deadline does not bind."""
    kit = RouteKit(instance)
    routes = greedy_construct(kit, normalise_routes(instance, ()), deadline=deadline)
    if time.perf_counter() < deadline:
        routes = LocalSearch(kit).run(routes, deadline=deadline)
    return routes


class GreedySolver:
    name: ClassVar[str] = "greedy"
    description: ClassVar[str] = "cheapest insertion with seed bundles for idle robots, then local search"
    params_type: ClassVar[type[GreedyParams]] = GreedyParams
    warm_start: ClassVar[bool] = True
    #: Deterministic: every tie is broken by index (``seed`` is unused).
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: GreedyParams | None = None) -> str | None:
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: GreedyParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p: GreedyParams = make_params(GreedyParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        kit = RouteKit(instance)
        start = normalise_routes(instance, initial or ())  # feasible: checked by the runner
        trace.offer(normalise_routes(instance, ()))
        trace.offer(start)
        fallback = fallback_plan(kit, budget)
        routes = greedy_construct(kit, start, bundles=p.bundles, deadline=deadline)
        trace.offer(routes)
        constructed = sum(kit.value(i, r) for i, r in enumerate(routes))
        if p.local_search and not budget.expired():
            routes = LocalSearch(kit).run(routes, deadline=deadline)
            trace.offer(routes)
        late = budget.expired()
        return trace.result(info={"constructed_value": constructed, **finish(trace, late, fallback)})
