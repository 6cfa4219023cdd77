"""The one plan check of index routes (``routes[i]`` = task indices of robot ``i``)."""

from __future__ import annotations

from numbers import Integral
from typing import Sequence

from mrta_opt.errors import InputError
from mrta_opt.evaluator import fits
from mrta_opt.instance import Instance

Routes = tuple[tuple[int, ...], ...]


def as_plan(instance: Instance, routes: Sequence[Sequence[int]], field: str = "initial") -> Routes:
    """``routes`` as m tuples; InputError naming ``field`` unless they are a plan of this
    instance: at most m routes of integer task indices in [0, n), each task at most once."""
    if isinstance(routes, (str, bytes)) or len(routes) > instance.m:
        raise InputError(field, f"expected at most m = {instance.m} routes")
    seen: set[int] = set()
    out = []
    for i, r in enumerate(routes):
        if isinstance(r, (str, bytes)):
            raise InputError(f"{field}[{i}]", "expected a list of task indices")
        for j in r:
            if isinstance(j, bool) or not isinstance(j, Integral) or not 0 <= j < instance.n:
                raise InputError(f"{field}[{i}]", f"expected task indices in [0, {instance.n}), got {j!r}")
            if j in seen:
                raise InputError(f"{field}[{i}]", f"task {int(j)} appears twice")
            seen.add(int(j))
        out.append(tuple(int(j) for j in r))
    return tuple(out + [()] * (instance.m - len(out)))


def within_capacity(instance: Instance, routes: Sequence[Sequence[int]]) -> bool:
    """Whether every route fits its robot in every resource (the evaluator's rule)."""
    return all(fits(instance, i, r) for i, r in enumerate(routes))


def feasible(instance: Instance, routes: Sequence[Sequence[int]]) -> bool:
    """A plan of this instance (see :func:`as_plan`) within capacity."""
    try:
        plan = as_plan(instance, routes)
    except InputError:
        return False
    return within_capacity(instance, plan)


def warm_start(instance: Instance, routes: Sequence[Sequence[int]]) -> Routes | None:
    """The warm-start rule, applied once by the runner before a solver sees the plan: a
    malformed plan is an InputError (``initial``); one over capacity is ignored (None)."""
    plan = as_plan(instance, routes)
    return plan if within_capacity(instance, plan) else None
