"""Genetic algorithm baseline (paper §5.3 (1)).

Chromosome: one gene per task, ``0`` = unallocated, ``1..m`` = robot (the paper's integer
encoding); fitness = objective of the plan the shared :class:`~mrta_opt.solvers.decoder.Decoder`
makes of it. Per generation: the best ``elite`` fraction is copied unchanged; every other child
comes from two parents picked by tournament, uniform crossover (each gene from either parent
with probability 1/2) applied with probability ``crossover`` (else a copy of the first
parent), then per-gene mutation to a uniformly random value in ``0..m``. The paper gives
generations, population, mutation, crossover and elite ratio; tournament size and the
crossover operator are our choices. All population operations are numpy array operations.

Stops after ``generations`` or at ``time_limit``, whichever comes first; the same seed gives
the same routes whenever the generations finish inside the limit. Warm start: a feasible
``initial`` plan is the first individual (and its routes are taught to the decoder, so the
GA never returns less than it); an infeasible one is ignored.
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
from mrta_opt.routes.search.driver import LocalSearch

#: Largest robot count the int16 gene type holds (with 0 = unallocated).
MAX_ROBOTS = 32766
#: Upper bounds of the size parameters (GA and PSO): the population is held as [size, n]
#: arrays, so an unbounded one (population = 1e9) ran out of memory before the time limit.
MAX_POPULATION = 10_000
MAX_GENERATIONS = 10_000_000


@dataclass(frozen=True)
class GaParams:
    """Defaults = paper §5.3 (1) where it gives a value."""

    generations: int = 1000  # paper
    population: int = 50  # paper
    mutation: float = 0.05  # paper: per-gene probability
    crossover: float = 0.7  # paper: probability a child is a crossover
    elite: float = 0.1  # paper: elite retention ratio
    tournament: int = 3  # ours: tournament size
    #: Polish the final plan with the shared local search (off: the paper's plain GA).
    local_search: bool = False

    def __post_init__(self) -> None:
        integer(self.generations, "params.generations", low=0, high=MAX_GENERATIONS)
        integer(self.population, "params.population", low=2, high=MAX_POPULATION)
        integer(self.tournament, "params.tournament", low=1, high=MAX_POPULATION)
        for name in ("mutation", "crossover", "elite"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InputError(f"params.{name}", f"must lie in [0, 1], got {getattr(self, name)!r}")


class GaSolver:
    name: ClassVar[str] = "ga"
    description: ClassVar[str] = "genetic algorithm on task->robot genes (paper §5.3 settings), shared decoder"
    params_type: ClassVar[type[GaParams]] = GaParams
    warm_start: ClassVar[bool] = True
    #: Same seed, same routes: ``generations`` is the budget (the time limit caps it).
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: GaParams | None = None) -> str | None:
        if instance.m > MAX_ROBOTS:
            return f"at most {MAX_ROBOTS} robots (int16 genes)"
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: GaParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p: GaParams = make_params(GaParams, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        deadline = budget.deadline
        rng = np.random.default_rng(seed)
        dec = Decoder(instance)
        n, m, size = instance.n, instance.m, p.population
        trace.offer(normalise_routes(instance, ()))
        if n == 0:
            return trace.result(info={"generations": 0, "evaluations": 0})

        fallback = fallback_plan(dec.kit, budget)
        pop = rng.integers(0, m + 1, size=(size, n), dtype=np.int16)
        if initial is not None:  # a feasible plan: the runner checked it (routes.validate)
            start = normalise_routes(instance, initial)
            dec.remember(start)  # so individual 0 scores what the plan is worth
            trace.offer(start)
            pop[0] = dec.encode(start)
        fit, done = dec.fitness_within(pop, deadline)
        evaluations = done
        best_fit = _record(dec, pop[:done], fit[:done], -math.inf, trace)
        initial_best = best_fit
        n_elite = min(size, max(1, round(p.elite * size))) if p.elite > 0 else 0
        n_child = size - n_elite
        gen = 0
        while gen < p.generations and done == size and not budget.expired():
            order = np.argsort(-fit, kind="stable")
            elites = pop[order[:n_elite]]
            # tournament: the fittest of `tournament` uniform draws (lowest index on ties)
            cand = rng.integers(0, size, size=(2 * n_child, p.tournament))
            winners = cand[np.arange(2 * n_child), np.argmax(fit[cand], axis=1)]
            mom, dad = pop[winners[:n_child]], pop[winners[n_child:]]
            cross = (rng.random(n_child) < p.crossover)[:, None] & (rng.random((n_child, n)) < 0.5)
            children = np.where(cross, dad, mom)
            mutate = rng.random((n_child, n)) < p.mutation
            children[mutate] = rng.integers(0, m + 1, size=int(mutate.sum()), dtype=np.int16)
            pop = np.concatenate([elites, children])
            fit, done = dec.fitness_within(pop, deadline)
            evaluations += done
            best_fit = _record(dec, pop[:done], fit[:done], best_fit, trace)
            if done < size:
                break  # out of time mid-generation
            gen += 1
        info = {
            "generations": gen,
            "evaluations": evaluations,
            "route_builds": dec.route_builds,
            "initial_best": initial_best,
        }
        late = gen < p.generations
        if late:
            info.update(finish(trace, late, fallback))  # before the polish, which then starts from it
        if p.local_search and not budget.expired():
            polished = LocalSearch(dec.kit).run(trace.best_routes, deadline=deadline)
            trace.offer(polished)
        late = late or budget.expired()
        info.update(finish(trace, late, None))
        return trace.result(info=info)


def _record(dec: Decoder, pop: np.ndarray, fit: np.ndarray, best_fit: float, trace: Trace) -> float:
    """Offer the best decoded row to the trace when it beats ``best_fit``; new best fitness."""
    if len(fit) == 0:
        return best_fit
    r = int(np.argmax(fit))
    if fit[r] > best_fit + 1e-9:
        trace.offer(dec.decode(pop[r]))
        return float(fit[r])
    return best_fit
