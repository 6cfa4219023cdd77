"""Policy registry: ``rolling:SOLVER[:K]``, built-in online policies by name, and plugins.

``rolling:SOLVER`` re-solves every round with a registered solver and hands out whole
routes; ``rolling:SOLVER:K`` commits only the first K tasks of each route (rolling horizon).

A plugin (e.g. ``learned/``) adds an entry point in the group ``mrta_opt.policies`` whose
target is a factory ``factory(*, time_limit: float, params: Mapping | None) -> Policy``
(a policy class with that constructor works as its own factory). Like a solver class, a
factory may name the modules it needs in ``requires`` and what to install in ``requires_hint``
(:func:`mrta_opt.solvers.registry.missing_requirement`).
"""

from __future__ import annotations

from typing import Any

from mrta_opt import fields, plugins
from mrta_opt.errors import InputError

ENTRY_POINT_GROUP = plugins.POLICIES
ROLLING = "rolling:"

#: name -> "module:factory", imported lazily.
BUILTIN: dict[str, str] = {
    "auction": "mrta_opt.dynamic.policies:AuctionPolicy",
    "nearest": "mrta_opt.dynamic.policies:NearestPolicy",
}


def _catalogue() -> dict[str, str]:
    cat = dict(BUILTIN)
    for name, target in plugins.entry_points(ENTRY_POINT_GROUP).items():
        cat.setdefault(name, target)
    return cat


def names() -> list[str]:
    return [f"{ROLLING}SOLVER[:K]", *_catalogue()]


def make_policy(spec: str, *, time_limit: float = 1.0, params: Any = None):
    """A fresh policy for ``spec`` (``rolling:<solver>`` or a registered name)."""
    if not isinstance(spec, str) or not spec:
        raise InputError("policy", "expected a policy name")
    time_limit = fields.time_limit(time_limit)
    if spec.startswith(ROLLING):
        from mrta_opt.dynamic.policies import RollingResolve

        solver, _, commit = spec[len(ROLLING) :].partition(":")
        if not solver:
            raise InputError("policy", "rolling: needs a solver name, e.g. rolling:ortools")
        if commit and not commit.isdigit():
            raise InputError("policy", f"rolling:{solver}:K needs an integer K >= 1, got {commit!r}")
        return RollingResolve(solver, time_limit=time_limit, params=params, commit=int(commit) if commit else None)
    cat = _catalogue()
    if spec not in cat:
        raise InputError("policy", f"unknown policy {spec!r} (known: {', '.join(names())})")
    factory = plugins.load(cat[spec], kind="policy", name=spec)
    from mrta_opt.solvers.registry import missing_requirement

    missing = missing_requirement(factory)
    if missing is not None:
        raise InputError("policy", f"policy {spec!r} {missing}")
    return factory(time_limit=time_limit, params=params)
