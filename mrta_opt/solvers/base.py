"""The one solver contract (v2): every solver is called the same way and returns :class:`SolveResult`.

Solvers work on index routes (``routes[i]`` = task indices robot ``i`` visits, in order) and
never print or compute a reported objective themselves beyond what their search needs; the
runner (:func:`mrta_opt.solvers.run.solve`) does the checking once: it builds the params
(an instance of ``params_type``, from a mapping of overrides), asks ``supports(instance,
params)``, validates a warm start (:func:`mrta_opt.routes.validate.warm_start`) and re-scores
the plan with the evaluator. CONTRIBUTING.md says how to add a solver.
"""

from __future__ import annotations

import dataclasses
import inspect
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Protocol, Sequence, TypeVar, runtime_checkable

from mrta_opt.errors import InputError
from mrta_opt.evaluator import IndexRoutes, objective
from mrta_opt.fields import typed
from mrta_opt.instance import Instance
from mrta_opt.tolerances import proven


@dataclass(frozen=True)
class SolveResult:
    """What a solver returns.

    ``routes``: one tuple of task indices per robot (length m). ``trace``: anytime
    ``(seconds, objective)`` pairs, non-decreasing in both. ``bound``: a proven upper bound on
    the optimum (None if the solver has none). ``optimal``: the solver proved optimality, i.e.
    ``bound`` equals the plan's objective within tolerance (:func:`mrta_opt.tolerances.proven`;
    :meth:`Trace.result` and the runner enforce it).
    """

    routes: tuple[tuple[int, ...], ...]
    optimal: bool = False
    bound: float | None = None
    trace: tuple[tuple[float, float], ...] = ()
    info: Mapping[str, Any] = field(default_factory=dict)


P = TypeVar("P")


@runtime_checkable
class Solver(Protocol[P]):
    """What a solver declares (class attributes) and offers (two methods)."""

    name: ClassVar[str]
    description: ClassVar[str]
    #: Whether ``solve`` uses ``initial``.
    warm_start: ClassVar[bool]
    #: Whether the same seed gives the same routes when the time limit does not bind (a solver
    #: that stops only at the time limit is not; its deterministic budget, if any, is a param).
    deterministic: ClassVar[bool]

    @property
    def params_type(self) -> type[P]:
        """Frozen dataclass of parameters; its defaults are the paper's values where it gives them."""

    def supports(self, instance: Instance, params: P | None = None) -> str | None:
        """None when the solver can take ``instance`` with ``params`` (None: the defaults),
        else the reason it refuses."""

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: P | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        """The plan within ``time_limit`` seconds; ``params`` is a ``params_type`` instance and
        ``initial`` (warm-start solvers only) a feasible plan of ``instance``."""


class Unsupported(InputError):
    """A solver refuses an instance (e.g. too large for an exact method)."""


def refusal(solver: Solver[P], instance: Instance, params: P) -> str | None:
    """``solver.supports(instance, params)``; a plugin written for the first contract, whose
    ``supports`` takes the instance only, is asked without the params."""
    try:
        accepted = inspect.signature(solver.supports).parameters.values()
    except (TypeError, ValueError):  # no signature to read: assume the current contract
        return solver.supports(instance, params)
    if len(accepted) >= 2 or any(a.kind is a.VAR_POSITIONAL for a in accepted):
        return solver.supports(instance, params)
    return solver.supports(instance)  # type: ignore[call-arg]


def make_params(params_type: type[P], params: P | Mapping[str, Any] | None) -> P:
    """Build a frozen params dataclass from None, an instance of it, or a mapping of overrides."""
    if params is None:
        return params_type()
    if isinstance(params, params_type):
        return params
    if not isinstance(params, Mapping):
        raise InputError("params", f"expected a mapping or {params_type.__name__}")
    known = {f.name: f for f in dataclasses.fields(params_type)}  # type: ignore[arg-type]  # a dataclass
    for key in params:
        if key not in known:
            raise InputError(
                f"params.{key}", f"unknown parameter for {params_type.__name__} (known: {', '.join(known)})"
            )
    values = {key: typed(v, known[key].type, f"params.{key}") for key, v in params.items()}
    try:
        return params_type(**values)
    except InputError:  # __post_init__ named the field itself (params.FIELD)
        raise
    except (TypeError, ValueError) as exc:
        raise InputError("params", str(exc)) from None


class Trace:
    """Anytime trace recorder: keeps the best-so-far routes and their (time, objective) steps."""

    def __init__(self, instance: Instance, start: float | None = None):
        self.instance = instance
        self.start = time.perf_counter() if start is None else start
        self.best_value = float("-inf")
        self.best_routes: tuple[tuple[int, ...], ...] = tuple(() for _ in range(instance.m))
        self.points: list[tuple[float, float]] = []

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def offer(self, routes: IndexRoutes, value: float | None = None) -> bool:
        """Record ``routes`` if better than the best so far; returns whether it was."""
        v = objective(self.instance, routes) if value is None else float(value)
        if v > self.best_value + 1e-9:
            self.best_value = v
            self.best_routes = tuple(tuple(int(j) for j in r) for r in routes)
            self.points.append((self.elapsed(), v))
            return True
        return False

    def result(self, **kw: Any) -> SolveResult:
        """The best plan as a :class:`SolveResult`; a claimed ``optimal`` stands only when the
        ``bound`` proves it (:func:`mrta_opt.tolerances.proven`), so a solver stopped by a gap
        tolerance reports its proven bound and no proof."""
        if kw.get("optimal"):
            kw["optimal"] = proven(kw.get("bound"), self.best_value)
        return SolveResult(routes=self.best_routes, trace=tuple(self.points), **kw)


def empty_routes(instance: Instance) -> tuple[tuple[int, ...], ...]:
    return tuple(() for _ in range(instance.m))


def normalise_routes(instance: Instance, routes: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Pad/convert to exactly m tuples of ints."""
    out = [tuple(int(j) for j in r) for r in routes]
    out += [()] * (instance.m - len(out))
    return tuple(out[: instance.m])


def exact_size_refusal(name: str, instance: Instance, max_tasks: int, max_arcs: int) -> str | None:
    """The shared size guard of the arc-based exact solvers (their models have m·(n+1)² arcs)."""
    arcs = instance.m * (instance.n + 1) ** 2
    if instance.n > max_tasks:
        return f"{name} is an exact method limited to n <= {max_tasks} tasks (got n = {instance.n})"
    if arcs > max_arcs:
        return f"{name} model would have m·(n+1)² = {arcs} arc variables, above the limit {max_arcs} (params.max_arcs)"
    return None
