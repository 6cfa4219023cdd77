"""An upper bound on any policy's episode return: the static relaxation, and a time-aware bound.

Why it bounds (DESIGN.md): each robot's completed tasks, in the order served, form a static
route from its start that fits its capacity, and the robot paid at least that route's
distance (it never serves a task it did not travel to) and its activation cost if it served
anything. So the episode's return is at most eq. 4 of a feasible static plan, hence at most
the static optimum — with all robots and tasks present at once, no fleet limit and no
horizon (removing those only enlarges the feasible set). Valid with noise off; with
``nint`` rounding up to rounding error (the triangle inequality can fail by < 1 per leg).

Tried in order: exact solvers (``brute-force``, ``cpsat``, ``milp``) when they accept the instance — their
proven optimum, else their proven bound — then the column-generation bound of the static
relaxation (``colgen``: :func:`mrta_opt.solvers.colgen.cg.colgen_bound`, the LP over routes
with robots at their arrival positions, timing ignored; its Lagrangian bound if stopped at
the time limit), ``mrta_opt.solvers.bound.upper_bound`` (the relaxation bound), and two cheap
ones of this module — the smallest wins: ``pooled-lp`` (:func:`aggregate_lp_bound`: an LP with
the fleet's capacity pooled and activation costs kept) and ``trivial`` (every task that fits
some robot alone, worth its reward minus distance_cost × its shortest possible incoming leg).
A bound below a feasible static value is wrong; it is ignored with a warning.

``colgen-timed`` (with a horizon; :func:`time_aware_bound`): the same column generation over the
dynamic instance itself with time put back (:mod:`mrta_opt.solvers.colgen.timing` derives
both additions from the simulator's semantics): robot classes split by arrival time; a time
resource per route (a robot cannot depart before its arrival or for a task before the task's
release, travels at ``speed``, earns a reward only when the service ends by the horizon); and,
with ``max_active_robots = M``, the row Σ (travel + service time of each route) ≤ ∫_0^H
min(M, robots arrived by t) dt (at most M robots are active at once, and a robot is active
throughout its work). Every robot's completed tasks satisfy both, so the bound still holds
for every policy (noise off) — but it bounds episodes, not static plans: it can be below the
static optimum, so it is checked against an episode's return (the online auction's), not a
static plan's. :func:`upper_bound` takes the smaller of the two bounds.

Where it does not help: on ``paper-dynamic`` and ``paper-table2-dynamic`` (horizon 330, routes
of a few dozen time units, 6 active of 15) neither addition binds and it equals the static
bound; there an episode that follows a good static plan (``StaticPlanPolicy(leave=True)``)
earns exactly that plan's value (``benchmarks/episode_bound.py``), so no valid episode bound
can be much below the static optimum on those sets: what is left is the static LP's gap.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL, evaluate
from mrta_opt.instance import Instance

EXACT = ("brute-force", "cpsat", "milp")


@dataclass(frozen=True)
class Bound:
    value: float
    #: "optimum" (proven static optimum), "bound" (an exact solver's proven bound), "colgen"
    #: (column generation), "relaxation" (mrta_opt.solvers.bound), "pooled-lp", "trivial", or
    #: "colgen-timed" (the time-aware column generation: an episode bound only).
    kind: str
    source: str


def static_relaxation(instance: Instance) -> Instance:
    """The same instance with everything present at t = 0, no horizon and no fleet limit."""
    return instance.replace(
        arrival_time=np.zeros(instance.m), release_time=np.zeros(instance.n), horizon=None, max_active_robots=None
    )


def _shortest_incoming(instance: Instance) -> np.ndarray:
    """``[n]`` shortest leg into each task: from some robot's start or from another task."""
    tt = instance.task_task_dist + np.diag(np.full(instance.n, np.inf))
    return np.minimum(instance.robot_task_dist.min(0), tt.min(0) if instance.n > 1 else np.inf)


def trivial_bound(instance: Instance) -> float:
    if instance.n == 0 or instance.m == 0:
        return 0.0
    fits_any = np.all(instance.demand[:, None, :] <= instance.capacity[None, :, :] + CAPACITY_TOL, axis=2)
    gain = instance.reward - instance.distance_cost * _shortest_incoming(instance)
    return float(np.where(np.any(fits_any, axis=1), np.maximum(gain, 0.0), 0.0).sum())


def feasible_value(static: Instance) -> float:
    """Eq. 4 of the online auction's plan for the static instance (a quick feasible value)."""
    from mrta_opt.dynamic.policies import AuctionPolicy
    from mrta_opt.dynamic.simulator import Simulator

    snap = Simulator(static).reset()
    if snap is None:
        return 0.0
    plan = AuctionPolicy().allocate(snap)
    ev = evaluate(static, plan)
    return max(0.0, ev.objective) if ev.feasible else 0.0


def _credible(value: float, floor: float, source: str) -> bool:
    if value >= floor - 1e-6 * max(1.0, abs(floor)):
        return True
    warnings.warn(
        f"{source} reported the upper bound {value:.6g} below a feasible value {floor:.6g}; ignoring it",
        RuntimeWarning,
        stacklevel=3,
    )
    return False


def aggregate_lp_bound(instance: Instance) -> float:
    """LP over pooled capacity: max Σ v_j x_j − Σ c_i y_i, Σ_j d_jk x_j ≤ Σ_i a_ik y_i, x, y ∈ [0, 1].

    ``v_j`` = r_j − distance_cost × (shortest possible incoming leg of j). Any plan maps to a
    feasible point (x = served, y = used; each robot's load fits its own capacity, so the
    pooled load fits the pooled capacity) with at least its value, so the LP optimum bounds.
    """
    from scipy.optimize import linprog

    n, m = instance.n, instance.m
    if n == 0 or m == 0:
        return 0.0
    fits_any = np.any(
        np.all(instance.demand[:, None, :] <= instance.capacity[None, :, :] + CAPACITY_TOL, axis=2), axis=1
    )
    value = instance.reward - instance.distance_cost * _shortest_incoming(instance)
    c = np.concatenate([-np.where(fits_any, value, 0.0), instance.activation_cost])
    a_ub = np.hstack([instance.demand.T, -instance.capacity.T])
    ub = np.concatenate([fits_any.astype(float), np.ones(m)])
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(instance.k), bounds=list(zip(np.zeros(n + m), ub)), method="highs")
    if res.status != 0:
        return trivial_bound(instance)
    # the LP optimum is exact up to solver tolerance; pad by it so the bound stays a bound
    return float(-res.fun) + 1e-7 * max(1.0, float(np.abs(instance.reward).sum()))


def episode_value(instance: Instance) -> float:
    """The return of one online-auction episode on ``instance`` (a value every episode bound
    must reach)."""
    from mrta_opt.dynamic.policies import AuctionPolicy
    from mrta_opt.dynamic.simulator import simulate

    return float(simulate(instance, AuctionPolicy()).return_)


def time_aware_bound(instance: Instance, *, time_limit: float = 30.0, seed: int = 0) -> Bound | None:
    """The ``colgen-timed`` bound (module docstring), None without a horizon (time restricts
    nothing then) or when it is not credible (below an episode's return: warned)."""
    from mrta_opt.solvers.colgen.cg import colgen_bound

    if instance.horizon is None or instance.n == 0 or instance.m == 0:
        return None
    cg = colgen_bound(instance, time_limit=time_limit, seed=seed, timed=True)
    source = "time-aware column generation" + ("" if cg.converged else " (stopped: Lagrangian bound)")
    if not cg.converged and cg.exact_rounds == 0:
        source = "time-aware column generation (stopped before an exact pricing: trivial bound)"
    if not _credible(cg.value, max(0.0, episode_value(instance)), source):
        return None
    return Bound(float(cg.value), "colgen-timed", source)


def upper_bound(
    instance: Instance,
    *,
    time_limit: float = 30.0,
    seed: int = 0,
    exact: tuple[str, ...] = EXACT,
    exact_max_tasks: int = 20,
    colgen: bool = True,
    timed: bool = True,
) -> Bound:
    """The best bound available within ``time_limit`` seconds per exact solver tried (and for
    the column generation, when ``colgen``; and again for the time-aware one, when ``timed``
    and ``colgen`` and the instance has a horizon): the smallest valid one.

    Exact solvers are tried only up to ``exact_max_tasks`` tasks: above that they rarely
    prove anything in a time a simulation run can afford.
    """
    best = static_bound(
        instance, time_limit=time_limit, seed=seed, exact=exact, exact_max_tasks=exact_max_tasks, colgen=colgen
    )
    if timed and colgen:
        tb = time_aware_bound(instance, time_limit=time_limit, seed=seed)
        if tb is not None and tb.value < best.value:
            return tb
    return best


def static_bound(
    instance: Instance,
    *,
    time_limit: float = 30.0,
    seed: int = 0,
    exact: tuple[str, ...] = EXACT,
    exact_max_tasks: int = 20,
    colgen: bool = True,
) -> Bound:
    """The best bound of the static relaxation (:func:`upper_bound` without the time-aware one)."""
    from mrta_opt.solvers import registry
    from mrta_opt.solvers.bound import upper_bound as relaxation_bound
    from mrta_opt.solvers.colgen.cg import colgen_bound
    from mrta_opt.solvers.run import solve

    static = static_relaxation(instance)
    # a feasible static value: any bound below it is wrong and is discarded (with a warning)
    floor = feasible_value(static)
    best = Bound(trivial_bound(static), "trivial", "trivial")  # always valid

    def consider(value: float, kind: str, source: str) -> None:
        nonlocal best
        if _credible(value, floor, source) and value < best.value:
            best = Bound(float(value), kind, source)

    for name in exact if instance.n <= exact_max_tasks else ():
        solver = registry.get(name)
        if solver.supports(static) is not None:
            continue
        sol, _ = solve(solver, static, time_limit=time_limit, seed=seed)
        if sol.optimal and sol.objective >= floor - 1e-6 * max(1.0, abs(floor)):
            return Bound(sol.objective, "optimum", name)
        if sol.bound is not None:
            consider(sol.bound, "bound", name)
    if colgen:
        cg = colgen_bound(static, time_limit=time_limit, seed=seed)
        consider(cg.value, "colgen", "column generation" + ("" if cg.converged else " (stopped: Lagrangian bound)"))
    value = relaxation_bound(static)
    consider(float(getattr(value, "value", value)), "relaxation", "mrta_opt.solvers.bound")
    consider(aggregate_lp_bound(static), "pooled-lp", "pooled-lp")
    return best
