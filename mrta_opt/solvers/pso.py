"""Particle swarm optimisation baseline (paper §5.3 (2)).

A particle is a real vector over tasks with positions in ``[0, m + 1)``; ``floor`` gives the
paper's integer allocation (``0`` = unallocated, ``1..m`` = robot), which the shared
:class:`~mrta_opt.solvers.decoder.Decoder` turns into a feasible plan and its fitness.
Standard global-best PSO, vectorised over the swarm::

    v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x),   |v| <= vmax,   x <- clip(x + v)

The paper gives iterations, swarm size, w, c1 and c2; the velocity clamp ``vmax`` (a fraction
of the position range ``m + 1``) and the initial velocities (uniform in ``[-vmax, vmax]``) are
our choices. Stops after ``iterations`` or at ``time_limit``; the same seed gives the same
routes whenever the iterations finish inside the limit. Warm start: the first particle sits in
the middle of the cells that encode a feasible ``initial`` plan (whose routes the decoder is
taught, so PSO never returns less than it); an infeasible one is ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.fields import integer
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.deadline import fallback_plan, finish
from mrta_opt.solvers.decoder import Decoder
from mrta_opt.solvers.ga import MAX_GENERATIONS, MAX_POPULATION, MAX_ROBOTS
from mrta_opt.routes.search.driver import LocalSearch


@dataclass(frozen=True)
class PsoParams:
    """Defaults = paper §5.3 (2) where it gives a value."""

    iterations: int = 1000  # paper
    swarm: int = 50  # paper
    w: float = 0.7  # paper: inertia weight
    c1: float = 1.5  # paper: cognitive factor
    c2: float = 1.5  # paper: social factor
    vmax: float = 0.2  # ours: velocity clamp as a fraction of the range m + 1
    #: Polish the final plan with the shared local search (off: the paper's plain PSO).
    local_search: bool = False

    def __post_init__(self) -> None:
        integer(self.iterations, "params.iterations", low=0, high=MAX_GENERATIONS)
        integer(self.swarm, "params.swarm", low=1, high=MAX_POPULATION)
        for name in ("w", "c1", "c2"):
            if not math.isfinite(getattr(self, name)) or abs(getattr(self, name)) > 1e6:
                raise InputError(
                    f"params.{name}", f"must be a finite number in [-1e6, 1e6], got {getattr(self, name)!r}"
                )
        if not 0 < self.vmax <= 1e6:
            raise InputError("params.vmax", f"must lie in (0, 1e6], got {self.vmax!r}")


class PsoSolver:
    name: ClassVar[str] = "pso"
    description: ClassVar[str] = "particle swarm over task->robot positions (paper §5.3 settings), shared decoder"
    params_type: ClassVar[type[PsoParams]] = PsoParams
    warm_start: ClassVar[bool] = True
    #: Same seed, same routes: ``iterations`` is the budget (the time limit caps it).
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: PsoParams | None = None) -> str | None:
        if instance.m > MAX_ROBOTS:
            return f"at most {MAX_ROBOTS} robots (int16 allocations)"
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: PsoParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p: PsoParams = make_params(PsoParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        rng = np.random.default_rng(seed)
        dec = Decoder(instance)
        n, m, size = instance.n, instance.m, p.swarm
        trace.offer(normalise_routes(instance, ()))
        if n == 0:
            return trace.result(info={"iterations": 0, "evaluations": 0})
        top = float(m + 1)
        hi = np.nextafter(top, 0.0)
        vmax = p.vmax * top

        fallback = fallback_plan(dec.kit, budget)
        x = rng.uniform(0.0, top, size=(size, n))
        v = rng.uniform(-vmax, vmax, size=(size, n))
        if initial is not None:  # a feasible plan: the runner checked it (routes.validate)
            start = normalise_routes(instance, initial)
            dec.remember(start)  # so particle 0 scores what the plan is worth
            trace.offer(start)
            x[0] = dec.encode(start) + 0.5
        fit, done = dec.fitness_within(_alloc(x), deadline)
        evaluations = done
        pbest, pbest_fit = x.copy(), fit.copy()
        g = int(np.argmax(fit))
        gbest, gbest_fit = x[g].copy(), float(fit[g])
        if done:
            trace.offer(dec.decode(_alloc(gbest)))
        initial_best = gbest_fit
        it = 0
        while it < p.iterations and done == size and not budget.expired():
            r1, r2 = rng.random((size, n)), rng.random((size, n))
            v = p.w * v + p.c1 * r1 * (pbest - x) + p.c2 * r2 * (gbest - x)
            np.clip(v, -vmax, vmax, out=v)
            x = np.clip(x + v, 0.0, hi)
            fit, done = dec.fitness_within(_alloc(x), deadline)
            evaluations += done
            better = fit > pbest_fit
            pbest[better], pbest_fit[better] = x[better], fit[better]
            g = int(np.argmax(pbest_fit))
            if pbest_fit[g] > gbest_fit + 1e-9:
                gbest, gbest_fit = pbest[g].copy(), float(pbest_fit[g])
                trace.offer(dec.decode(_alloc(gbest)))
            if done < size:
                break  # out of time mid-iteration
            it += 1
        info = {
            "iterations": it,
            "evaluations": evaluations,
            "route_builds": dec.route_builds,
            "initial_best": initial_best,
        }
        late = it < p.iterations
        if late:
            info.update(finish(trace, late, fallback))  # before the polish, which then starts from it
        if p.local_search and not budget.expired():
            trace.offer(LocalSearch(dec.kit).run(trace.best_routes, deadline=deadline))
        late = late or budget.expired()
        info.update(finish(trace, late, None))
        return trace.result(info=info)


def _alloc(x: np.ndarray) -> np.ndarray:
    return np.floor(x).astype(np.int16)
