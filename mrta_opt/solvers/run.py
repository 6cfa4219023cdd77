"""Run any registered solver and score its plan with the evaluator."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

from mrta_opt import fields
from mrta_opt.evaluator import IndexRoutes, evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.routes.validate import warm_start
from mrta_opt.solution import Solution
from mrta_opt.solvers import registry
from mrta_opt.solvers.base import Solver, SolveResult, Unsupported, make_params, normalise_routes, refusal
from mrta_opt.tolerances import proven


def solve(
    solver: str | Solver[Any],
    instance: Instance,
    *,
    time_limit: float = 10.0,
    seed: int = 0,
    params: Any = None,
    initial: IndexRoutes | None = None,
) -> tuple[Solution, SolveResult]:
    """Solve ``instance``; the returned Solution's scores come from the evaluator alone.

    ``params``: None, a mapping of overrides or a ``params_type`` instance; the solver gets
    the instance, and ``supports`` sees it too (a ``max_tasks`` override counts at the gate).
    A claimed optimum whose bound lies above the evaluated objective beyond tolerance
    (:func:`mrta_opt.tolerances.proven`) is withdrawn, in the Solution and the returned result."""
    s = registry.get(solver) if isinstance(solver, str) else solver
    time_limit = fields.time_limit(time_limit)
    seed = fields.seed(seed)
    params = make_params(s.params_type, params)
    reason = refusal(s, instance, params)
    if reason is not None:
        raise Unsupported("solver", f"{s.name} does not support {instance.name or 'this instance'}: {reason}")
    # the one warm-start rule: malformed is an InputError, over capacity is ignored
    initial = warm_start(instance, initial) if initial is not None and s.warm_start else None
    t0 = time.perf_counter()
    result = s.solve(instance, time_limit=float(time_limit), seed=seed, params=params, initial=initial)
    runtime = time.perf_counter() - t0
    routes = normalise_routes(instance, result.routes)
    ev = evaluate_indices(instance, routes)
    if result.optimal and ev.feasible and result.bound is not None and not proven(result.bound, ev.objective):
        # the one optimality rule, whatever the solver: a bound above the plan proves no optimum
        # (an infeasible plan keeps its claim, so the bench flags it as 'claimed optimal but infeasible')
        result = dataclasses.replace(
            result,
            optimal=False,
            info={
                **result.info,
                "uncertified": (
                    f"bound {result.bound:.9g} is above the objective {ev.objective:.9g}: optimality not proven"
                ),
            },
        )
    named = {instance.robot_ids[i]: [instance.task_ids[j] for j in r] for i, r in enumerate(routes)}
    sol = Solution.from_evaluation(
        instance=instance.name,
        solver=s.name,
        routes=named,
        evaluation=ev,
        runtime_s=runtime,
        optimal=result.optimal and ev.feasible,
        bound=result.bound,
        seed=seed,
        trace=result.trace,
    )
    return sol, result
