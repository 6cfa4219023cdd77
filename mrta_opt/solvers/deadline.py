"""What the heuristics do about a time limit that binds: a fallback first plan, and saying so.

Every heuristic checks its deadline inside its loops and keeps its best plan so far; on a large
instance that plan may still be empty when time runs out (a GA whose first individual did not
decode, a greedy step that did not finish). So each one first makes the cheap
:func:`~mrta_opt.routes.first_plan.first_plan` within a share of the limit and, when its own
work was cut by the deadline, offers that plan to the trace too. When the deadline does not
bind the fallback is not offered, so the solver's own result stays what it was.

:func:`stop_info` is the ``info`` the solver returns about it: ``stopped: "time_limit"`` when
the deadline cut its work, and ``empty_at_deadline: True`` when the plan it returns is empty
for that reason (``mrta solve`` prints one line on stderr then; see :func:`stop_message`).

The integer engines (OR-Tools, PyVRP) build dense ``(n + m)²`` models, which alone took longer
than the limit on large instances: :func:`model_cap` says how many tasks their model may hold
under a limit, and :func:`model_tasks` / :func:`restrict` make that model from the first plan's
tasks and the most promising others; the tasks left out stay unserved.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from mrta_opt.budget import MaxRuntime
from mrta_opt.instance import Instance
from mrta_opt.routes.first_plan import first_plan
from mrta_opt.routes.kit import RouteKit
from mrta_opt.solvers.base import Trace

#: Share of the time limit the fallback first plan may take at most. It finishes in
#: milliseconds up to a few hundred tasks; only where it cannot finish in this share (n in the
#: thousands) does the share bind, and there the solvers' own work is cut by the deadline
#: anyway (at n = 10 000, 10 s, the whole first plan, 3.8 s, beat every heuristic's own result
#: made with 7.5 s).
FIRST_PLAN_SHARE = 0.5


def fallback_plan(kit: RouteKit, budget: MaxRuntime | Trace, time_limit: float | None = None) -> list[list[int]]:
    """:func:`first_plan` stopped at ``FIRST_PLAN_SHARE`` of the limit (counted from now, never
    past the deadline). ``budget`` is the solver's :class:`~mrta_opt.budget.MaxRuntime`; the
    first form, ``fallback_plan(kit, trace, time_limit)``, still works for plugins."""
    if not isinstance(budget, MaxRuntime):
        budget = MaxRuntime(time_limit, start=budget.start)  # type: ignore[arg-type]
    return first_plan(kit, deadline=budget.child(FIRST_PLAN_SHARE).deadline)


def finish(trace: Trace, late: bool, fallback: list[list[int]] | None) -> dict[str, Any]:
    """Offer ``fallback`` when ``late`` (the deadline cut the solver's own work) and return
    :func:`stop_info`."""
    if late and fallback is not None:
        trace.offer(fallback)
    return stop_info(trace, late)


def stop_info(trace: Trace, late: bool) -> dict[str, Any]:
    """``{"stopped": "time_limit"}`` (plus ``"empty_at_deadline": True`` when the best plan is
    empty) if ``late``, else ``{}``."""
    if not late:
        return {}
    out: dict[str, Any] = {"stopped": "time_limit"}
    if not any(trace.best_routes):
        out["empty_at_deadline"] = True
    return out


def stop_message(solver: str, info: Mapping[str, Any]) -> str | None:
    """The one line ``mrta solve`` prints on stderr for an empty plan returned at the deadline."""
    if info.get("empty_at_deadline"):
        return f"{solver}: time limit reached before any plan; returning the empty plan"
    return None


# ------------------------------------------------------------ capped models
#: Tasks an integer engine's dense model may hold per sqrt(second) of time limit: building the
#: (n + m)² matrices costs about 0.5 µs an entry here, and the engines need most of the limit
#: to search, so the model grows with the square root of the limit (700 tasks at 2 s, 1 600
#: at 10 s).
MODEL_TASKS_PER_SQRT_S = 500


def model_cap(time_limit: float, max_tasks: int) -> int:
    """How many tasks a dense model may hold under ``time_limit`` (at most ``max_tasks``)."""
    return max(1, min(max_tasks, max(50, int(MODEL_TASKS_PER_SQRT_S * math.sqrt(time_limit)))))


def model_tasks(instance: Instance, first: Sequence[Sequence[int]], cap: int) -> np.ndarray:
    """The tasks a capped model holds, ascending: those ``first`` (a plan) serves, then the rest
    by their best single-task value, ``reward - distance_cost * leg from the nearest robot``
    (ties: lower index), up to ``cap``."""
    served = sorted({j for r in first for j in r})[:cap]
    chosen = np.zeros(instance.n, dtype=bool)
    chosen[served] = True
    if len(served) < cap:
        value = instance.reward - instance.distance_cost * instance.robot_task_dist.min(axis=0)
        order = np.lexsort((np.arange(instance.n), -value))
        rest = order[~chosen[order]][: cap - len(served)]
        chosen[rest] = True
    return np.flatnonzero(chosen)


def restrict(instance: Instance, keep: np.ndarray) -> Instance:
    """``instance`` with only the tasks ``keep`` (ascending indices); task ``t`` of the result
    is task ``keep[t]`` of ``instance``."""
    return instance.replace(
        task_ids=tuple(instance.task_ids[j] for j in keep),
        task_pos=instance.task_pos[keep],
        demand=instance.demand[keep],
        reward=instance.reward[keep],
        release_time=instance.release_time[keep],
        service_time=instance.service_time[keep],
    )


def lift(keep: np.ndarray, routes: Sequence[Sequence[int]]) -> list[list[int]]:
    """Routes of a :func:`restrict`-ed instance in the full instance's task indices."""
    return [[int(keep[t]) for t in r] for r in routes]


def lower(keep: np.ndarray, routes: Sequence[Sequence[int]]) -> list[list[int]]:
    """The part of full-instance ``routes`` on the kept tasks, in the restricted indices."""
    where = {int(j): t for t, j in enumerate(keep)}
    return [[where[j] for j in r if j in where] for r in routes]
