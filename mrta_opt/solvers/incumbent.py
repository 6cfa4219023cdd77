"""The exact solvers' opening: a trivial instance is solved at once; otherwise the first
incumbents are the empty plan, ``initial`` and what the greedy solver returns."""

from __future__ import annotations

from mrta_opt.budget import MaxRuntime
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.solvers.base import SolveResult, Trace, empty_routes
from mrta_opt.solvers.greedy import greedy_plan


def open_exact(trace: Trace, initial: IndexRoutes | None, greedy_start: bool, budget: MaxRuntime) -> SolveResult | None:
    """The result for an instance without tasks or robots, else None after offering the
    incumbents (``initial`` is feasible: the runner checked it; greedy never runs past the
    deadline of ``budget``) to ``trace``."""
    instance = trace.instance
    trace.offer(empty_routes(instance), 0.0)
    if instance.n == 0 or instance.m == 0:
        return trace.result(optimal=True, bound=0.0, info={"status": "trivial"})
    if initial is not None:
        trace.offer(initial)
    if greedy_start:
        trace.offer(greedy_plan(instance, budget.deadline))  # what greedy would return
    return None
