"""Allocation policies for dynamic episodes: the contract and the built-in ones.

A policy answers each round's :class:`~mrta_opt.dynamic.snapshot.Snapshot` with
``{robot_id: [task_id, ...]}`` for some allocable robots (paper §4: sequential task queues
that the robots then execute). Built-ins:

- :class:`RollingResolve` — re-solve the residual static instance of every round with any
  registered solver (``rolling:ortools``, ``rolling:pyvrp``, …).
- :class:`AuctionPolicy` (``auction``) — the paper's Auction baseline as an online rule:
  tasks by decreasing reward, each sold to the allocable robot whose cheapest insertion
  earns the most, if positive; standby robots whose winnings do not cover their activation
  cost are struck out and the auction rerun.
- :class:`NearestPolicy` (``nearest``) — each allocable robot takes its nearest fitting
  tasks; trivial and fast, for speed tests.
- :class:`StaticPlanPolicy` — hands out a fixed static plan (for the consistency check).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from mrta_opt.dynamic.residual import allocation_from_routes, residual_instance, routes_from_allocation
from mrta_opt.dynamic.snapshot import Allocation, RobotView, Snapshot
from mrta_opt.errors import InputError
from mrta_opt.evaluator import fits
from mrta_opt.routes.distance import point_path
from mrta_opt.routes.insertion import best_position
from mrta_opt.routes.kit import RouteKit
from mrta_opt.solvers.auction import sell
from mrta_opt.tolerances import CAPACITY_TOL
from mrta_opt.fields import integer
from mrta_opt.solvers import registry
from mrta_opt.solvers.base import Solver, normalise_routes

if TYPE_CHECKING:
    from mrta_opt.solution import Solution


@runtime_checkable
class Policy(Protocol):
    name: str

    def reset(self, seed: int) -> None:
        """Start a new episode (drop any memory of the last one)."""

    def allocate(self, snapshot: Snapshot) -> Allocation:
        """Lists for some of ``snapshot.robots``, using only ``snapshot.tasks``."""


class RollingResolve:
    """Solve each round's residual instance (:mod:`~mrta_opt.dynamic.residual`) with a static solver.

    The solver gets ``time_limit`` seconds and seed ``seed + round``. With ``commit=None``
    every robot is handed its whole planned route (the robot then executes it, K_i = 0);
    with ``commit=k`` only the first k tasks of each route, the rest of the plan staying in
    the pool to be re-planned when that robot is allocable again (classic rolling horizon:
    more rounds, more reaction to arrivals). Solvers that accept a warm start get the
    previous plan's uncommitted part restricted to the robots and tasks still available and
    to what still fits; with ``commit=None`` that is nearly always empty.
    """

    def __init__(self, solver: str | Solver, time_limit: float = 1.0, params: Any = None,
                 commit: int | None = None):
        if commit is not None:
            integer(commit, "commit", low=1)
        self.solver = registry.get(solver) if isinstance(solver, str) else solver
        self.time_limit = float(time_limit)
        self.params = params
        self.commit = commit
        self.name = f"rolling:{self.solver.name}" + ("" if commit is None else f":{commit}")
        self.reset(0)

    def reset(self, seed: int) -> None:
        self.seed = int(seed)
        self._previous: dict[str, list[str]] = {}
        self.last_solution: Solution | None = None
        self.warm_starts = 0

    def allocate(self, snapshot: Snapshot) -> Allocation:
        from mrta_opt.solvers.run import solve

        inst = residual_instance(snapshot)
        initial = None
        if self.solver.warm_start and self._previous:
            routes = routes_from_allocation(inst, self._previous)
            for i, r in enumerate(routes):  # keep, in order, each task that still fits
                kept: list[int] = []
                for j in r:
                    if fits(inst, i, [*kept, j]):
                        kept.append(j)
                routes[i] = kept
            initial = routes if any(routes) else None
            self.warm_starts += initial is not None
        sol, result = solve(self.solver, inst, time_limit=self.time_limit,
                            seed=self.seed + snapshot.round, params=self.params, initial=initial)
        self.last_solution = sol
        plan = allocation_from_routes(inst, normalise_routes(inst, result.routes))
        if self.commit is None:
            self._previous = plan
            return plan
        self._previous = {r: ts[self.commit:] for r, ts in plan.items() if len(ts) > self.commit}
        return {r: ts[: self.commit] for r, ts in plan.items()}


class AuctionPolicy:
    """Online auction (paper's Auction baseline): the static auction
    (:func:`mrta_opt.solvers.auction.sell`) on each round's residual instance, one sale per task
    in decreasing reward order, with closed routes ending at each robot's original start.

    Each task goes to the robot whose cheapest insertion earns the most (reward − distance
    cost), if positive. A single task rarely pays a standby robot's activation cost, so
    activation is settled per bundle: after a pass, every standby robot whose won list is
    worth less than its activation cost (reward − distance cost − c_i <= 0) is struck out and
    the auction rerun without it, until every deploying robot pays for itself.
    """

    name = "auction"

    def __init__(self, time_limit: float | None = None, params: Any = None):
        del time_limit  # takes no budget: a single pass per bidder set
        if params:
            raise InputError(f"params.{next(iter(params))}", "the auction policy takes no parameters")

    def reset(self, seed: int) -> None:
        pass

    def allocate(self, snapshot: Snapshot) -> Allocation:
        inst = residual_instance(snapshot)
        starts = np.array([r.start for r in snapshot.robots], float).reshape(-1, 2)
        kit = RouteKit(inst, ends=starts if snapshot.return_to_start else None)
        robots = list(range(inst.m))
        while True:
            routes, _ = sell(kit, robots, charge_activation=False)
            # with return_to_start the way back from where the robot stands was due anyway
            back = [kit.dc * kit.dist[kit.start(i)][kit.end(i)] if kit.closed else 0.0 for i in range(inst.m)]
            net = {i: kit.value(i, r) + back[i] for i, r in enumerate(routes)
                   if r and not snapshot.robots[i].deployed}
            losing = [i for i, v in net.items() if v <= 0]
            if not losing:
                return allocation_from_routes(inst, routes)
            robots.remove(min(losing, key=lambda i: (net[i], snapshot.robots[i].index)))


class NearestPolicy:
    """Each allocable robot chains its ``tasks_per_robot`` nearest fitting open tasks."""

    name = "nearest"

    def __init__(self, time_limit: float | None = None, params: Any = None, tasks_per_robot: int = 1):
        del time_limit
        params = dict(params or {})
        unknown = set(params) - {"tasks_per_robot"}
        if unknown:
            raise InputError(f"params.{sorted(unknown)[0]}", "unknown parameter for nearest (known: tasks_per_robot)")
        self.tasks_per_robot = integer(params.get("tasks_per_robot", tasks_per_robot),
                                       "params.tasks_per_robot", low=1)

    def reset(self, seed: int) -> None:
        pass

    def allocate(self, snapshot: Snapshot) -> Allocation:
        tasks, robots = snapshot.tasks, snapshot.robots
        if not tasks or not robots:
            return {}
        cols = snapshot.task_arrays().columns
        pos_t, dem_t = cols[:2], cols[2:-1]  # [2, n], [K, n]
        # every robot's first choice at once: its nearest fitting task (the first of the
        # nearest, as argmin), taken if still free when its turn comes (a task taken is set
        # infinitely far for all), else looked up again; then its next choices, from the last
        # task chosen. The arrays are [robot, coordinate or resource, task]: numpy reduces the
        # short middle axis along the tasks (over a short last axis it is slow), with the same
        # sums, x² + y².
        lim = np.array([r.remaining for r in robots], float).reshape(len(robots), -1, 1) + CAPACITY_TOL
        xy = np.array([r.position for r in robots], float).reshape(-1, 2, 1)
        far = np.where((dem_t <= lim).all(1), ((pos_t - xy) ** 2).sum(1), np.inf)
        first = far.argmin(1).tolist()
        free = [True] * len(tasks)
        left = len(tasks)
        out: dict[str, list[str]] = {}
        for a, r in enumerate(robots):
            j = first[a]
            if not free[j]:
                j = int(far[a].argmin())
            if far[a, j] == np.inf:
                continue  # nothing free fits it
            free[j] = False
            far[:, j] = np.inf
            left -= 1
            chosen = [tasks[j].id]
            if self.tasks_per_robot > 1:
                rem = np.asarray(r.remaining, float)[:, None] - dem_t[:, j, None]
                cand = np.flatnonzero(far[a] < np.inf)  # free and fitting (what is left fits in fewer)
                while cand.size and len(chosen) < self.tasks_per_robot:
                    cand = cand[(dem_t[:, cand] <= rem + CAPACITY_TOL).all(0)]
                    if not cand.size:
                        break
                    j = int(cand[((pos_t[:, cand] - pos_t[:, j, None]) ** 2).sum(0).argmin()])
                    free[j] = False
                    far[:, j] = np.inf
                    left -= 1
                    chosen.append(tasks[j].id)
                    rem = rem - dem_t[:, j, None]
                    cand = cand[cand != j]
            out[r.id] = chosen
            if not left:
                break
        return out


class StaticPlanPolicy:
    """Gives each robot its list of a fixed plan the first time the robot is allocable."""

    name = "static-plan"

    def __init__(self, routes: Mapping[str, Sequence[str]]):
        self.routes = {r: list(ts) for r, ts in routes.items()}
        self.reset(0)

    def reset(self, seed: int) -> None:
        self._given: set[str] = set()

    def allocate(self, snapshot: Snapshot) -> Allocation:
        open_ids = {t.id for t in snapshot.tasks}
        out = {}
        for r in snapshot.robots:
            if r.id in self._given or not self.routes.get(r.id):
                continue
            out[r.id] = [t for t in self.routes[r.id] if t in open_ids]
            open_ids.difference_update(out[r.id])
            self._given.add(r.id)
        return {r: ts for r, ts in out.items() if ts}


# ---------------------------------------------------------------- sequencers
def cheapest_insertion_order(snapshot: Snapshot, robot: RobotView, tasks: Sequence) -> list[str]:
    """Order ``tasks`` (TaskViews) for ``robot``: insert by decreasing reward at the cheapest place."""
    tasks = sorted(tasks, key=lambda t: (-t.reward, t.index))
    d, start, end = point_path([t.position for t in tasks], robot.position,
                               robot.start if snapshot.return_to_start else None, snapshot.distance_rounding)
    route: list[int] = []
    for j in range(len(tasks)):
        route.insert(best_position(d, start, end, route, j)[1], j)
    return [tasks[j].id for j in route]


def nearest_neighbour_order(snapshot: Snapshot, robot: RobotView, tasks: Sequence) -> list[str]:
    """Order ``tasks`` by repeatedly going to the nearest one not yet visited."""
    left = list(tasks)
    here, out = robot.position, []
    while left:
        t = min(left, key=lambda t: (snapshot.leg(here, t.position), t.index))
        left.remove(t)
        out.append(t.id)
        here = t.position
    return out
