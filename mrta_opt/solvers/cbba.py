"""Consensus-Based Bundle Algorithm (Choi, Brunet & How 2009), simulated synchronously.

Every round has the two CBBA phases:

1. *Bundle construction* — each robot repeatedly adds the task with the highest valid bid to
   its bundle (order of addition) and path (cheapest insertion position). The score of a task
   is its marginal value on the path, ``reward - distance_cost * added length``, minus an
   activation charge: ``"amortised"`` (default) charges ``activation_cost / E`` per task, where
   ``E`` = the bundle limit or the number of average-demand tasks the robot's capacity holds,
   whichever is smaller; ``"first"`` charges the whole activation cost to the first task.
   Bids are *warped* — a task's bid is ``min(score, previous bid in the bundle)`` — so bids
   never grow along a bundle, the diminishing-marginal-gain property CBBA's convergence proof
   needs (path scores with insertion and activation costs lack it). A bid is valid when it
   beats the robot's current view of the winning bid (ties: lower robot index), it is
   positive, the task fits the remaining capacity and the bundle is shorter than ``L_t``.
2. *Consensus* — every robot receives its neighbours' (winning bids y, winners z, timestamps
   s) and applies the decision table of Choi et al. (2009, Table 1): update, reset or leave
   per task; then drops the first task it was outbid on and every task added after it
   (releasing their bids).

The communication graph is ``"all"`` (all-to-all) or ``"ring"`` (robot i hears i-1 and i+1).
It stops when all robots agree on every winner and bid and a round changes nothing
(conflict-free), or at ``max_rounds`` / the time limit; ``info["rounds"]`` says how many rounds
ran and ``info["converged"]`` whether consensus was reached. Should it not be, conflicts are
resolved by the lower robot index. Finally robots whose route value is not positive are sent
home (the amortised charge may undercount activation), and ``local_search`` (off by default)
polishes the result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.deadline import fallback_plan, finish
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.search.driver import LocalSearch

UPDATE, RESET, LEAVE = 1, 2, 0


@dataclass(frozen=True)
class CbbaParams:
    #: Bundle length limit L_t (None: no limit beyond capacity).
    bundle_limit: int | None = None
    #: "amortised" or "first" (see module docstring).
    activation: str = "amortised"
    #: "all" (all-to-all) or "ring".
    graph: str = "all"
    max_rounds: int = 1000
    #: Polish the result with the shared local search (off: plain CBBA).
    local_search: bool = False

    def __post_init__(self) -> None:
        if self.activation not in ("amortised", "first"):
            raise ValueError("activation must be 'amortised' or 'first'")
        if self.graph not in ("all", "ring"):
            raise ValueError("graph must be 'all' or 'ring'")
        if self.bundle_limit is not None and self.bundle_limit < 1:
            raise ValueError("bundle_limit must be >= 1 or None")
        if self.max_rounds < 1:
            raise ValueError("max_rounds must be >= 1")


def _better(bid: float, robot: int, y: float, z: int) -> bool:
    """Whether (bid, robot) beats the winning (y, z); ties go to the lower robot index."""
    return bid > y or (bid == y and z >= 0 and robot < z)


def decide(i: int, k: int, zk: int, yk: float, zi: int, yi: float, sk: np.ndarray, si: np.ndarray) -> int:
    """CBBA decision rule (Choi et al. 2009, Table 1) for receiver i hearing sender k about
    one task: sender's view (zk, yk), receiver's (zi, yi), timestamps sk / si (per robot)."""
    if zk == k:
        if zi == i:
            return UPDATE if _better(yk, k, yi, zi) else LEAVE
        if zi == k or zi < 0:
            return UPDATE
        return UPDATE if (sk[zi] > si[zi] or _better(yk, k, yi, zi)) else LEAVE
    if zk == i:
        if zi == i or zi < 0:
            return LEAVE
        if zi == k:
            return RESET
        return RESET if sk[zi] > si[zi] else LEAVE
    if zk < 0:
        if zi == k:
            return UPDATE
        if zi == i or zi < 0:
            return LEAVE
        return UPDATE if sk[zi] > si[zi] else LEAVE
    m = zk  # sender believes a third robot m wins
    if zi == i:
        return UPDATE if (sk[m] > si[m] and _better(yk, m, yi, zi)) else LEAVE
    if zi == k:
        return UPDATE if sk[m] > si[m] else RESET
    if zi == m or zi < 0:
        return UPDATE if sk[m] > si[m] else LEAVE
    nn = zi  # receiver believes a fourth robot n wins
    if sk[m] > si[m] and sk[nn] > si[nn]:
        return UPDATE
    if sk[m] > si[m] and _better(yk, m, yi, zi):
        return UPDATE
    if sk[nn] > si[nn] and si[m] > sk[m]:
        return RESET
    return LEAVE


class CbbaSolver:
    name: ClassVar[str] = "cbba"
    description: ClassVar[str] = "consensus-based bundle algorithm (Choi et al. 2009), synchronous rounds"
    params_type: ClassVar[type[CbbaParams]] = CbbaParams
    warm_start: ClassVar[bool] = False
    #: Deterministic: every tie is broken by robot index (``seed`` is unused).
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: CbbaParams | None = None) -> str | None:
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: CbbaParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p: CbbaParams = make_params(CbbaParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        kit = RouteKit(instance)
        n, m = kit.n, kit.m
        trace.offer(normalise_routes(instance, ()))
        if n == 0 or m == 0:
            return trace.result(info={"rounds": 0, "converged": True, "conflicts": 0, "winners": ()})
        limit = n if p.bundle_limit is None else p.bundle_limit
        charge = self._charges(instance, limit, p.activation)
        first_charge = p.activation == "first"
        if p.graph == "all":
            neighbours = [[k for k in range(m) if k != i] for i in range(m)]
        else:
            neighbours = [sorted({(i - 1) % m, (i + 1) % m} - {i}) for i in range(m)]

        fallback = fallback_plan(kit, budget)
        bundle: list[list[int]] = [[] for _ in range(m)]
        path: list[list[int]] = [[] for _ in range(m)]
        y = np.zeros((m, n))
        z = np.full((m, n), -1, dtype=np.int64)
        s = np.zeros((m, m))
        rounds, converged, cut = 0, False, False
        while rounds < p.max_rounds and not budget.expired():
            rounds += 1
            before = (y.copy(), z.copy(), [list(b) for b in bundle])
            for i in range(m):
                if self._build(
                    kit,
                    i,
                    bundle[i],
                    path[i],
                    y[i],
                    z[i],
                    limit,
                    kit.act[i] if first_charge else charge[i],
                    first_charge,
                    deadline,
                ):
                    cut = True
                    break
            if cut or self._consensus(
                i_count=m, neighbours=neighbours, y=y, z=z, s=s, t=float(rounds), deadline=deadline
            ):
                cut = True  # a round cut short: the paths built so far are resolved below
                break
            for i in range(m):
                self._release(i, bundle[i], path, y[i], z[i])
            unchanged = np.array_equal(before[0], y) and np.array_equal(before[1], z) and before[2] == bundle
            agreed = bool((z == z[0]).all() and (y == y[0]).all())
            if unchanged and agreed:
                converged = True
                break
        claimed = [j for r in path for j in r]
        conflicts = len(claimed) - len(set(claimed))
        routes = self._resolve(kit, path)
        trace.offer(routes)
        if p.local_search and not budget.expired():
            trace.offer(LocalSearch(kit).run(routes, deadline=deadline))
        winners = tuple(int(w) for w in z[0])
        late = cut or (not converged and rounds < p.max_rounds) or budget.expired()
        return trace.result(
            info={
                "rounds": rounds,
                "converged": converged,
                "conflicts": conflicts,
                "winners": winners,
                **finish(trace, late, fallback),
            }
        )

    @staticmethod
    def _charges(instance: Instance, limit: int, mode: str) -> list[float]:
        if mode == "first":
            return [0.0] * instance.m
        mean = instance.demand.mean(axis=0) if instance.n else np.zeros(instance.k)
        out = []
        for i in range(instance.m):
            fit = [instance.capacity[i, k] / mean[k] for k in range(instance.k) if mean[k] > 0]
            expected = max(1, min(limit, math.floor(min(fit)) if fit else limit))
            out.append(float(instance.activation_cost[i]) / expected)
        return out

    @staticmethod
    def _build(
        kit: RouteKit,
        i: int,
        bundle: list[int],
        path: list[int],
        yi: np.ndarray,
        zi: np.ndarray,
        limit: int,
        charge: float,
        first_charge: bool,
        deadline: float = math.inf,
    ) -> bool:
        """Grow robot ``i``'s bundle; True when ``deadline`` cut it short (what it holds stays
        consistent: every task added has its bid and winner set)."""
        load = kit.load(bundle)
        y_list, z_list = yi.tolist(), zi.tolist()
        last_bid = y_list[bundle[-1]] if bundle else math.inf
        while len(bundle) < limit:
            best, pick = -math.inf, None
            extra = charge if (not first_charge or not bundle) else 0.0
            for j in range(kit.n):
                if not j % 512 and time.perf_counter() >= deadline:
                    return True
                if z_list[j] == i or not kit.fits_with(i, load, j):
                    continue
                ins, pos = kit.best_insertion(i, path, j)
                bid = min(kit.reward[j] - kit.dc * ins - extra, last_bid)
                if bid <= 0.0 or not _better(bid, i, y_list[j], z_list[j]):
                    continue
                if bid > best:
                    best, pick = bid, (j, pos)
            if pick is None:
                return False
            j, pos = pick
            bundle.append(j)
            path.insert(pos, j)
            y_list[j], z_list[j] = best, i
            yi[j], zi[j] = best, i
            last_bid = best
            load = [a + b for a, b in zip(load, kit.demand[j])]
        return False

    @staticmethod
    def _consensus(
        *,
        i_count: int,
        neighbours: list[list[int]],
        y: np.ndarray,
        z: np.ndarray,
        s: np.ndarray,
        t: float,
        deadline: float = math.inf,
    ) -> bool:
        """True when ``deadline`` cut the exchange short (some messages unread)."""
        # Synchronous: everyone hears what the others held at the end of bundle construction.
        y0, z0, s0 = y.copy(), z.copy(), s.copy()
        for i in range(i_count):
            s0[i, i] = t  # a robot's own information is always current
        for i in range(i_count):
            for k in neighbours[i]:
                if time.perf_counter() >= deadline:
                    return True
                yk, zk, sk = y0[k].tolist(), z0[k].tolist(), s0[k]
                si = s[i].copy()
                si[i] = t
                for j in range(y.shape[1]):
                    act = decide(i, k, zk[j], yk[j], int(z[i, j]), float(y[i, j]), sk, si)
                    if act == UPDATE:
                        y[i, j], z[i, j] = yk[j], zk[j]
                    elif act == RESET:
                        y[i, j], z[i, j] = 0.0, -1
        for i in range(i_count):
            new = s[i].copy()
            for k in neighbours[i]:
                new = np.maximum(new, s0[k])
                new[k] = t
            new[i] = t
            s[i] = new
        return False

    @staticmethod
    def _release(i: int, bundle: list[int], path: list[list[int]], yi: np.ndarray, zi: np.ndarray) -> None:
        """Drop the first outbid task and everything added after it."""
        for pos, j in enumerate(bundle):
            if zi[j] != i:
                for later in bundle[pos + 1 :]:
                    if zi[later] == i:
                        yi[later], zi[later] = 0.0, -1
                keep = set(bundle[:pos])
                del bundle[pos:]
                path[i] = [x for x in path[i] if x in keep]
                return

    @staticmethod
    def _resolve(kit: RouteKit, path: list[list[int]]) -> list[list[int]]:
        """Conflict-free routes (lower robot index keeps a contested task), without robots
        whose route is not worth its cost."""
        taken: set[int] = set()
        routes = []
        for i, r in enumerate(path):
            r = [j for j in r if j not in taken]
            taken.update(r)
            routes.append(r if kit.value(i, r) > 0.0 else [])
        return routes
