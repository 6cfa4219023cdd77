"""A trained policy as an ``mrta_opt`` solver (contract v2, ``mrta_opt/solvers/base.py``), its
"+ls" variant, and as a simulator policy: the one adapter every learned method uses.

A method's solver subclasses :class:`PolicySolver` and says only what is its own: how to load
its policy from a checkpoint (:meth:`PolicySolver.load`, cached per file version with
:func:`cached_loader`), why it refuses an instance (:meth:`PolicySolver.check`), how long its
first plan is expected to take (:meth:`PolicySolver.estimate`) and how it plans
(:meth:`PolicySolver.plan`). The adapter does the rest the same way for all:

- ``supports`` loads (and warms) the policy with the params ``solve`` will use, before the
  solve's clock starts; a missing default checkpoint is a refusal naming the command that
  makes it (``missing_hint``), a missing named one is ``solve``'s one-line error;
- ``solve`` keeps the time limit, asking its budget (:class:`mrta_opt.budget.MaxRuntime`,
  no clock arithmetic here): a policy expected to outrun half the time left is not started
  (the empty plan, then the cheap first plan), otherwise a fallback first plan is made first
  and competes when the policy runs late; the evaluator scores every plan;
- the "+ls" variant is the same class with ``polishes = True``: the toolkit's local search
  then polishes the best plan up to the deadline (``deterministic`` false: it stops at a local
  optimum or at the limit).

This module does not import torch (the registries import it to list solvers).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Callable, ClassVar

from mrta_opt.budget import MaxRuntime
from mrta_opt.errors import InputError
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, make_params, normalise_routes
from mrta_opt.solvers.deadline import stop_info
from mrta_opt.solvers.registry import missing_requirement

#: What a learned policy imports only when it runs, and what to install when it is missing: the
#: registries read both (``requires``/``requires_hint``), so without torch ``mrta solvers`` says
#: so, ``--solvers all`` skips these solvers and naming one is a one-line error.
REQUIRES = ("torch",)
LEARNED_EXTRA = "needs the learned extra (pip install -c constraints.txt -e '.[learned]')"


def cached_loader(build: Callable[..., Any], maxsize: int = 8) -> Callable[..., Any]:
    """``load(path, *args)``: ``build(path, *args)`` cached per file version (resolved path
    and modification time), so a retrained checkpoint is read again and a solve never is.
    ``load.cache_clear()`` empties the cache."""

    @functools.lru_cache(maxsize=maxsize)
    def cached(path: str, mtime: int, *args: Any) -> Any:
        return build(path, *args)

    def load(path: str | Path, *args: Any) -> Any:
        p = Path(path)
        return cached(str(p.resolve()), p.stat().st_mtime_ns, *args)

    load.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
    load.cache_info = cached.cache_info  # type: ignore[attr-defined]
    return load


def missing_checkpoint(name: str, path: Path, config: str) -> str:
    """The one line that says a default checkpoint is absent and which command makes it."""
    from learned.kit.config import config_hint

    return (
        f"no trained {name} checkpoint at {path}; make one with `mrta train --config {config_hint(config)}"
        f" -o runs/{config}` and pass params.checkpoint=runs/{config}/checkpoint.pt "
        f"(or copy it to {path})"
    )


class PolicySolver:
    """The solver adapter (see the module). Subclasses set the solver contract's class
    attributes and ``default_checkpoint``, and implement :meth:`load` and :meth:`plan`."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    params_type: ClassVar[type] = object
    warm_start: ClassVar[bool] = False
    #: Greedy decoding (and sampling from ``seed``) repeats exactly; "+ls" variants are False.
    deterministic: ClassVar[bool] = True
    requires: ClassVar[tuple[str, ...]] = REQUIRES
    requires_hint: ClassVar[str] = LEARNED_EXTRA
    #: the checkpoint used when ``params.checkpoint`` is empty
    default_checkpoint: ClassVar[Path] = Path()
    #: the config (``learned/configs/<method>/NAME.toml``) that makes the default checkpoint: the
    #: messages for a missing checkpoint name it
    train_config: ClassVar[str | None] = None
    #: the default checkpoint ships with the package: a missing one is solve()'s error, not a
    #: refusal (a refusal lets ``--solvers all`` skip a method that was never trained)
    ships_checkpoint: ClassVar[bool] = False
    #: the "+ls" variant: polish the best plan with the toolkit's local search
    polishes: ClassVar[bool] = False
    #: offer the empty plan before the policy's (the policy's plan never scores below it)
    empty_first: ClassVar[bool] = False

    # ------------------------------------------------------------------ the method's part
    def load(self, path: Path, params: Any) -> Any:
        """The policy of the checkpoint at ``path`` for ``params`` (cached: :func:`cached_loader`)."""
        raise NotImplementedError

    def plan(
        self, instance: Instance, policy: Any, params: Any, seed: int, deadline: float
    ) -> tuple[IndexRoutes | None, dict[str, Any]]:
        """The policy's plan (None: not made) and what to report of it (``stopped`` when the
        deadline cut it). ``deadline``: the budget's (a ``time.perf_counter()`` value)."""
        raise NotImplementedError

    def check(self, instance: Instance, policy: Any, params: Any) -> str | None:
        """Why the policy cannot plan ``instance`` (e.g. its K), else None."""
        k = getattr(policy, "k", None)
        if k is not None and instance.k != k:
            return f"the checkpoint was trained for K = {k} resources, instance has K = {instance.k}"
        return None

    def estimate(self, instance: Instance, params: Any) -> float:
        """Seconds the policy's first plan is expected to take (it cannot stop half-way)."""
        return 0.0

    def describe(self, policy: Any, params: Any) -> dict[str, Any]:
        """What ``info`` says of the policy (its sequencer, decode, ...)."""
        return {}

    def refuse(self, path: Path) -> str | None:
        """Why the checkpoint file at ``path`` is not one of this method's, else None."""
        return None

    def checkpoint_of(self, params: Any) -> Path:
        given = getattr(params, "checkpoint", "") if params is not None else ""
        return Path(given or self.default_checkpoint)

    # ---------------------------------------------------------------------- the contract
    def missing(self, path: Path, named: bool) -> str:
        """The one line for a checkpoint that is not there (naming the command that makes it)."""
        if not self.train_config:
            return f"{path} not found"
        hint = missing_checkpoint(self.name, Path(self.default_checkpoint), self.train_config)
        return f"{path} not found; {hint}" if named or self.ships_checkpoint else hint

    def policy_for(self, params: Any) -> Any:
        """The policy ``params`` names (its checkpoint, or the default), or one InputError line."""
        if missing_requirement(self) is not None:
            raise InputError(self.name, LEARNED_EXTRA)
        path = self.checkpoint_of(params)
        if not path.is_file():
            raise InputError("params.checkpoint", self.missing(path, bool(getattr(params, "checkpoint", ""))))
        wrong = self.refuse(path)
        if wrong is not None:
            raise InputError("params.checkpoint", wrong)
        return self.load(path, params)

    def supports(self, instance: Instance, params: Any = None) -> str | None:
        missing = missing_requirement(self)
        if missing is not None:
            return missing
        p = params if isinstance(params, self.params_type) else self.params_type()
        path = self.checkpoint_of(p)
        named = bool(getattr(p, "checkpoint", ""))
        if not path.is_file():
            # a path the user named (or a shipped default): solve() raises the one-line error
            return None if named or self.ships_checkpoint else self.missing(path, named)
        wrong = self.refuse(path)
        if wrong is not None:
            return None if named else wrong  # (a checkpoint the user named: solve() raises naming it)
        # warm the cache with the policy solve() will use (its params are part of the key):
        # loading it there instead put a checkpoint load inside the timed solve
        return self.check(instance, self.load(path, p), p)

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: Any = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        from mrta_opt.routes.first_plan import first_plan
        from mrta_opt.routes.kit import RouteKit
        from mrta_opt.solvers.deadline import fallback_plan

        p = make_params(self.params_type, params)
        budget = MaxRuntime(time_limit)
        trace = Trace(instance, start=budget.start)
        policy = self.policy_for(p)
        reason = self.check(instance, policy, p)
        if reason is not None:
            raise InputError("instance", reason)
        info = self.describe(policy, p)
        share = 0.5 if self.polishes else 1.0  # of the time left the cheap first plan may take
        if self.empty_first:
            trace.offer(normalise_routes(instance, ()))
        if self.estimate(instance, p) > 0.5 * budget.remaining():
            # the policy's first plan cannot stop half-way: do not start it; the cheap first
            # plan instead (half the time left when a local search follows)
            trace.offer(normalise_routes(instance, ()))
            trace.offer(first_plan(RouteKit(instance), deadline=budget.rest(share).deadline))
            info.update(stopped="time_limit", skipped="the policy would outrun the time limit")
        else:
            fallback = fallback_plan(RouteKit(instance), budget)
            routes, extra = self.plan(instance, policy, p, seed, budget.deadline)
            if routes is not None:
                trace.offer(routes)
            info.update(extra)
            if routes is None or "stopped" in extra or budget.expired():
                trace.offer(fallback)  # the policy ran late: the fallback competes
                info["stopped"] = "time_limit"
        if self.polishes:
            from mrta_opt.routes.search.driver import improve

            # the local search is deterministic; it stops at a local optimum or at the time limit
            trace.offer(improve(RouteKit(instance), trace.best_routes, deadline=budget.deadline))
        info.update(stop_info(trace, "stopped" in info or budget.expired()))
        result = trace.result()
        return SolveResult(routes=result.routes, trace=result.trace, info=info)


def simulator_policy(
    solver: type[PolicySolver], default: Callable[[], Path], train_config: str | None = None
) -> Callable[..., Any]:
    """The simulator policy factory (``mrta_opt.policies``: ``(*, time_limit, params)``) of a
    solver's policy, from the checkpoint ``default()`` (looked up at each call) unless
    ``params.checkpoint`` names another; ``train_config`` makes that default. The policy needs
    no time budget (a forward pass per round); ``time_limit`` is accepted for the contract."""

    def factory(*, time_limit: float = 1.0, params: Any = None) -> Any:
        class Dynamic(solver):  # type: ignore[valid-type,misc]
            default_checkpoint = default()

        if train_config is not None:
            Dynamic.train_config = train_config
        s = Dynamic()
        return s.policy_for(make_params(s.params_type, params))

    factory.__doc__ = f"Simulator policy {solver.name!r} (learned.kit.solver.simulator_policy)."
    factory.requires, factory.requires_hint = REQUIRES, LEARNED_EXTRA  # type: ignore[attr-defined]
    return factory
