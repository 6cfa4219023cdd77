"""Sequential single-item auction baseline (paper §5.3 (4)).

"Robots act as bidders, with bids defined as net profit from task execution. Tasks are ranked
by reward and auctioned sequentially. Each task is allocated to the robot offering the highest
marginal profit." Here: tasks go in order of reward (highest first; ties: lower index); every
robot that still has room bids the marginal net profit of inserting the task at the cheapest
place in its current route, ``reward - distance_cost * added length``, minus its activation
cost when its route is still empty (so idle robots bid low, as the paper's net-profit bid
implies). The highest bid wins (ties: lower robot index); a task without a positive bid stays
unallocated. Deterministic; ``local_search`` (off by default, i.e. the paper's auction) polishes
the result with the shared local search. :func:`sell` is the auction itself; the online auction
policy (:class:`mrta_opt.dynamic.policies.AuctionPolicy`) runs it on each round's residual
instance.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar, Sequence

from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.deadline import fallback_plan, finish
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.search.driver import LocalSearch
from mrta_opt.tolerances import EPS


@dataclass(frozen=True)
class AuctionParams:
    #: Polish the auction's plan with the shared local search (off: the paper's auction).
    local_search: bool = False


def sell(
    kit: RouteKit, robots: Sequence[int] | None = None, *, charge_activation: bool = True, deadline: float = math.inf
) -> tuple[list[list[int]], list[tuple[int, int]]]:
    """One auction over all tasks, by decreasing reward (ties: lower index): each goes to the
    bidder (``robots``; default all) whose cheapest insertion earns the most, less its activation
    cost while its route is empty when ``charge_activation``; no bid above EPS, no sale (ties:
    the lower robot index). Returns the routes (one per robot of the kit) and the (task, robot
    or -1) awards in auction order; past ``deadline`` the remaining tasks are not sold."""
    routes: list[list[int]] = [[] for _ in range(kit.m)]
    loads = [[0.0] * kit.k for _ in range(kit.m)]
    bidders = range(kit.m) if robots is None else sorted(robots)
    awarded: list[tuple[int, int]] = []
    for j in sorted(range(kit.n), key=lambda j: (-kit.reward[j], j)):
        if time.perf_counter() > deadline:
            break
        best, win = EPS, None
        for i in bidders:
            if not kit.fits_with(i, loads[i], j):
                continue
            ins, pos = kit.best_insertion(i, routes[i], j)
            bid = kit.reward[j] - kit.dc * ins - (kit.act[i] if charge_activation and not routes[i] else 0.0)
            if bid > best:
                best, win = bid, (i, pos)
        if win is None:
            awarded.append((j, -1))
            continue
        i, pos = win
        routes[i].insert(pos, j)
        loads[i] = [x + y for x, y in zip(loads[i], kit.demand[j])]
        awarded.append((j, i))
    return routes, awarded


class AuctionSolver:
    name: ClassVar[str] = "auction"
    description: ClassVar[str] = "sequential auction in reward order, bids = marginal net profit (paper §5.3)"
    params_type: ClassVar[type[AuctionParams]] = AuctionParams
    warm_start: ClassVar[bool] = False
    #: Deterministic: every tie is broken by index (``seed`` is unused).
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: AuctionParams | None = None) -> str | None:
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: AuctionParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p: AuctionParams = make_params(AuctionParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        kit = RouteKit(instance)
        trace.offer(normalise_routes(instance, ()))
        fallback = fallback_plan(kit, budget)
        routes, awarded = sell(kit, deadline=deadline)
        trace.offer(routes)
        if p.local_search and not budget.expired():
            trace.offer(LocalSearch(kit).run(routes, deadline=deadline))
        late = len(awarded) < kit.n or budget.expired()
        return trace.result(info={"awarded": tuple(awarded), **finish(trace, late, fallback)})
