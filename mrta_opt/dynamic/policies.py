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

from bisect import bisect_left
from operator import le
from typing import TYPE_CHECKING, Any, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from mrta_opt.dynamic.residual import allocation_from_routes, residual_instance, routes_from_allocation
from mrta_opt.dynamic.snapshot import Allocation, RobotView, Snapshot
from mrta_opt.errors import InputError
from mrta_opt.evaluator import fits
from mrta_opt.distance import point_path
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

    def __init__(self, solver: str | Solver, time_limit: float = 1.0, params: Any = None, commit: int | None = None):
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
        sol, result = solve(
            self.solver,
            inst,
            time_limit=self.time_limit,
            seed=self.seed + snapshot.round,
            params=self.params,
            initial=initial,
        )
        self.last_solution = sol
        plan = allocation_from_routes(inst, normalise_routes(inst, result.routes))
        if self.commit is None:
            self._previous = plan
            return plan
        self._previous = {r: ts[self.commit :] for r, ts in plan.items() if len(ts) > self.commit}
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
            net = {i: kit.value(i, r) + back[i] for i, r in enumerate(routes) if r and not snapshot.robots[i].deployed}
            losing = [i for i, v in net.items() if v <= 0]
            if not losing:
                return allocation_from_routes(inst, routes)
            robots.remove(min(losing, key=lambda i: (net[i], snapshot.robots[i].index)))


_NONE = (None, None)
# ndarray.all / .sum without their Python-level wrappers (the same reductions)
_all, _sum = np.logical_and.reduce, np.add.reduce


class NearestPolicy:
    """Each allocable robot chains its ``tasks_per_robot`` nearest fitting open tasks."""

    name = "nearest"

    def __init__(self, time_limit: float | None = None, params: Any = None, tasks_per_robot: int = 1):
        del time_limit
        params = dict(params or {})
        unknown = set(params) - {"tasks_per_robot"}
        if unknown:
            raise InputError(f"params.{sorted(unknown)[0]}", "unknown parameter for nearest (known: tasks_per_robot)")
        self.tasks_per_robot = integer(params.get("tasks_per_robot", tasks_per_robot), "params.tasks_per_robot", low=1)

        self._memo: tuple | None = None  # see allocate

    #: Remembered robots are matched task by task only against this many added tasks at most.
    _FEW = 8

    def reset(self, seed: int) -> None:
        self._memo = None

    def allocate(self, snapshot: Snapshot) -> Allocation:
        """Robot by robot, in the snapshot's order: the nearest fitting task still free (the
        lowest row of the nearest, as argmin over the rows), then from there the next, up to
        ``tasks_per_robot``.

        Between rounds of one simulator the policy remembers the robots it gave nothing: such a
        robot, seen again with the same view (it was not assigned since, so it has not moved or
        consumed), fitted none of the tasks free at its turn, and those are held now unless
        given back; so only the tasks open now that were not open and left free then can fit
        it, and it is matched against those alone (a few, task by task, with the same
        arithmetic). The other robots are matched against all open tasks at once in arrays.
        """
        tasks, robots = snapshot.tasks, snapshot.robots
        if not tasks or not robots:
            return {}
        src = snapshot.source
        # the simulator's snapshots list the open tasks by ascending index (src.open)
        opened: tuple[int, ...] | None = src.open if src is not None and src.tasks is tasks else None
        memo = self._memo if opened is not None and self._memo is not None and self._memo[0] is src.table else None
        now: set[int] = set(opened) if opened is not None else set()
        added: list[int] = []  # rows that may fit a remembered robot
        if memo is not None:
            new = now - memo[1]
            if len(new) <= self._FEW:
                added = sorted(bisect_left(opened, j) for j in new)  # type: ignore[arg-type]
            else:
                memo = None
        if memo is not None:
            known = memo[2]
            fresh = [a for a, r in enumerate(robots) if known.get(r.index, _NONE)[0] is not r]
        else:
            known, fresh = {}, list(range(len(robots)))
        cols = snapshot.task_arrays().columns if fresh else None
        if cols is not None:
            pos_t, dem_t = cols[:2], cols[2:-1]  # [2, n], [K, n]
            # every fresh robot's first choice at once: [robot, coordinate or resource, task]
            # arrays, numpy reducing the short middle axis along the tasks (over a short last
            # axis it is slow), with the same sums, x² + y²; a task taken is set infinitely far
            sub = [robots[a] for a in fresh]
            lim = np.array([r.remaining for r in sub], float).reshape(len(sub), -1, 1) + CAPACITY_TOL
            xy = np.array([r.position for r in sub], float).reshape(-1, 2, 1)
            far = np.where(_all(dem_t <= lim, axis=1), _sum((pos_t - xy) ** 2, axis=1), np.inf)
            first = far.argmin(1).tolist()
        row_of = dict(zip(fresh, range(len(fresh))))
        free = [True] * len(tasks)
        taken: list[int] = []
        out: dict[str, list[str]] = {}
        for a, r in enumerate(robots):
            f = row_of.get(a)
            if f is None:  # remembered: only the added rows can fit it
                lim = known[r.index][1]
                for j in added:
                    if free[j] and all(map(le, tasks[j].demand, lim)):
                        break
                else:
                    continue  # none fits it
                chosen_rows = self._among(tasks, added, free, r)
                if not chosen_rows:
                    continue
                for j in chosen_rows:
                    free[j] = False
                    if cols is not None:
                        far[:, j] = np.inf
                taken += chosen_rows
                out[r.id] = [tasks[j].id for j in chosen_rows]
            else:
                j = first[f]
                if not free[j]:
                    j = int(far[f].argmin())
                if far[f, j] == np.inf:
                    continue  # nothing free fits it
                free[j] = False
                far[:, j] = np.inf
                taken.append(j)
                chosen = [tasks[j].id]
                if self.tasks_per_robot > 1:
                    rem = np.asarray(r.remaining, float)[:, None] - dem_t[:, j, None]
                    cand = (far[f] < np.inf).nonzero()[0]  # free and fitting (what is left fits in fewer)
                    while cand.size and len(chosen) < self.tasks_per_robot:
                        cand = cand[_all(dem_t[:, cand] <= rem + CAPACITY_TOL, axis=0)]
                        if not cand.size:
                            break
                        j = int(cand[_sum((pos_t[:, cand] - pos_t[:, j, None]) ** 2, axis=0).argmin()])
                        free[j] = False
                        far[:, j] = np.inf
                        taken.append(j)
                        chosen.append(tasks[j].id)
                        rem = rem - dem_t[:, j, None]
                        cand = cand[cand != j]
                out[r.id] = chosen
            if len(taken) == len(tasks):
                break
        if opened is not None:
            # for the next round: the tasks open and left free now, and the robots given nothing
            now.difference_update([opened[j] for j in taken])
            kept = {}
            for r in robots:
                if r.id not in out:
                    e = known.get(r.index)
                    kept[r.index] = e if e is not None and e[0] is r else (r, [v + CAPACITY_TOL for v in r.remaining])
            self._memo = (src.table, now, kept)
        return out

    def _among(self, tasks: Sequence, rows: list[int], free: list[bool], robot: RobotView) -> list[int]:
        """The rows (of ``rows``, ascending) robot takes, as :meth:`allocate`'s arrays would: the
        nearest fitting free one (the lowest of the nearest), then from each the next."""
        (x, y), rem = robot.position, list(robot.remaining)
        chosen: list[int] = []
        cand = [j for j in rows if free[j]]
        while cand and len(chosen) < self.tasks_per_robot:
            lim = [v + CAPACITY_TOL for v in rem]
            best, best_d2 = -1, 0.0
            for j in cand:
                t = tasks[j]
                if all(map(le, t.demand, lim)):
                    dx, dy = t.position[0] - x, t.position[1] - y
                    d2 = dx * dx + dy * dy
                    if best < 0 or d2 < best_d2:
                        best, best_d2 = j, d2
            if best < 0:
                break
            chosen.append(best)
            cand.remove(best)
            t = tasks[best]
            (x, y), rem = t.position, [v - d for v, d in zip(rem, t.demand)]
        return chosen


class StaticPlanPolicy:
    """Gives each robot its list of a fixed plan the first time the robot is allocable.

    With ``leave``, a deployed robot that is allocable again (its list done) is made to leave:
    it is given one open task that does not fit what it has left, so it is exhausted before
    departing (no distance, no reward; the task goes back to the pool) and frees its active
    slot for the queue (with ``max_active_robots`` an idle robot that some task still fits
    would otherwise hold it). So a plan runs as an episode when the fleet limit allows.
    """

    name = "static-plan"

    def __init__(self, routes: Mapping[str, Sequence[str]], *, leave: bool = False):
        self.routes = {r: list(ts) for r, ts in routes.items()}
        self.leave = bool(leave)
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
        out = {r: ts for r, ts in out.items() if ts}
        if self.leave:
            for r in snapshot.robots:
                if r.id in out or not r.deployed:
                    continue
                t = next(
                    (
                        t
                        for t in snapshot.tasks
                        if t.id in open_ids and any(d > x + CAPACITY_TOL for d, x in zip(t.demand, r.remaining))
                    ),
                    None,
                )
                if t is not None:
                    out[r.id] = [t.id]
                    open_ids.discard(t.id)
        return out


# ---------------------------------------------------------------- sequencers
def cheapest_insertion_order(snapshot: Snapshot, robot: RobotView, tasks: Sequence) -> list[str]:
    """Order ``tasks`` (TaskViews) for ``robot``: insert by decreasing reward at the cheapest place."""
    tasks = sorted(tasks, key=lambda t: (-t.reward, t.index))
    d, start, end = point_path(
        [t.position for t in tasks],
        robot.position,
        robot.start if snapshot.return_to_start else None,
        snapshot.distance_rounding,
    )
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
