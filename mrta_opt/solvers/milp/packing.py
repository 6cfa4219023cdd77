"""The MILP's set-packing model over enumerated routes (``formulation="routes"``).

Second formulation, ``formulation="routes"`` (and the ``"auto"`` default when it fits
``max_states``): set packing over enumerated routes. For every class of identical robots,
:mod:`mrta_opt.solvers.route_enum` lists every capacity-feasible task subset with its
shortest order (exact Held–Karp), dropping subsets that are beaten by one of their own
one-task-smaller subsets; then ``max Σ v_S z_S`` s.t. each task in at most one chosen
subset and at most |class| subsets per class. Its LP relaxation is far tighter than the arc
model's and it has no robot symmetry at all; it is exact because every optimal plan is a
packing of such subsets. Beyond ``max_states`` enumeration states the arc model is used.
The route LP is solved by column generation (pricing in numpy); an incumbent from greedy
packing (or a short MIP over the best reduced-cost columns) then fixes every column whose
reduced cost shows it cannot be in a better plan, and HiGHS solves the MIP on the rest.
"""

from __future__ import annotations

import math

import highspy
import numpy as np

from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.milp import highs as hi
from mrta_opt.solvers.base import SolveResult
from mrta_opt.solvers.route_enum import enumerate_columns
from mrta_opt.solvers.symmetry import robot_classes
from mrta_opt.tolerances import gap, proven


def solve_routes(instance, p, trace, budget: MaxRuntime, seed) -> SolveResult:
    n, m = instance.n, instance.m
    classes = robot_classes(instance)
    states = p.max_states
    deadline = budget.at(p.enumeration_time_share)
    cols_of = []
    for cls in classes:
        cols = enumerate_columns(instance, cls[0], states, deadline)
        states -= cols.states
        cols_of.append(cols)
    value = np.concatenate([c.value for c in cols_of])
    masks = np.concatenate([c.masks for c in cols_of])
    klass = np.concatenate([np.full(len(c.masks), q, dtype=np.int64) for q, c in enumerate(cols_of)])
    local = np.concatenate([np.arange(len(c.masks)) for c in cols_of])
    member = ((masks[:, None] >> np.arange(n)) & 1).astype(bool)
    limit = np.array([len(cls) for cls in classes], dtype=float)
    extra = {"formulation": "routes", "columns": int(len(value))}

    def plan(selected) -> list[list[int]]:
        routes: list[list[int]] = [[] for _ in range(m)]
        free = [list(cls) for cls in classes]
        for k in selected:
            routes[free[klass[k]].pop(0)] = cols_of[klass[k]].order(int(local[k]), n)
        return routes

    if len(value) == 0:
        trace.offer(tuple(() for _ in range(m)), 0.0)
        return trace.result(optimal=True, bound=0.0, info={"status": "Optimal", **extra})
    # 1. LP relaxation and its duals, by column generation over the enumerated columns
    #    (HiGHS's simplex is slow on 10^5 columns; pricing them in numpy is not). For any
    #    packing x and duals pi, sigma >= 0: value(x) <= dual_obj + sum of rc over x, so
    #    dual_obj + (the n largest positive rc) is a valid bound at every iteration, and
    #    columns with very negative rc can be fixed to 0 below.
    nrow = n + len(limit)
    active = np.argsort(-value, kind="stable")[: p.lp_batch]
    while True:
        h = packing_model(p, seed, value[active], member[active], klass[active], limit, integer=False)
        finished = hi.execute(h, budget, p)
        duals = np.asarray(h.getSolution().row_dual) if finished else np.zeros(0)
        if len(duals) != nrow:
            duals = np.zeros(nrow)
        elif duals.sum() < 0:
            duals = -duals  # HiGHS's sign convention for a maximisation
        duals = np.maximum(duals, 0.0)
        pi, sigma = duals[:n], duals[n:]
        rc = value - member @ pi - sigma[klass]
        if not finished or h.getModelStatus() != highspy.HighsModelStatus.kOptimal or budget.expired():
            break
        rc_new = rc.copy()
        rc_new[active] = -np.inf
        new = np.flatnonzero(rc_new > 1e-9)
        if len(new) == 0:
            break
        new = new[np.argsort(-rc_new[new], kind="stable")[: p.lp_batch]]
        active = np.concatenate([active, new])
    dual_obj = float(pi.sum() + sigma @ limit)
    pos = float(np.sort(np.maximum(rc, 0.0))[-n:].sum())
    lp_bound = dual_obj + pos
    # 2. incumbent: greedy packings (by reduced cost, by value) and the initial plan
    best_sel, best_val = [], 0.0
    for order in (np.lexsort((-value, -rc)), np.argsort(-value, kind="stable")):
        sel, val = _greedy(order, masks, klass, value, limit)
        if val > best_val:
            best_sel, best_val = sel, val
    # the incumbent from solve() (greedy, initial) as columns, when each of its routes is one
    known = _as_columns(trace.best_routes, classes, masks, klass)
    if known is not None and value[known].sum() > best_val:
        best_sel, best_val = known, float(value[known].sum())
    trace.offer(plan(best_sel), best_val)
    lb = max(best_val, trace.best_value)
    tol = 1e-7 * (1.0 + abs(lb))
    keep = np.flatnonzero(rc >= lb - lp_bound - tol)
    out_of_time = budget.expired()
    if len(keep) > p.restricted_columns and not out_of_time:
        # greedy was too weak to fix many columns: a short MIP over the columns of best
        # reduced cost usually finds a near-optimal plan, which then fixes most of the rest
        top = np.union1d(np.argsort(-rc, kind="stable")[: p.restricted_columns], np.asarray(best_sel, dtype=np.int64))
        hr = packing_model(p, seed, value[top], member[top], klass[top], limit, integer=True)
        _, _, vals = hi.run(hr, budget.rest(0.25), np.isin(top, best_sel).astype(float), p)
        if vals is not None:
            chosen = top[np.flatnonzero(vals > 0.5)]
            if value[chosen].sum() > best_val:
                best_sel, best_val = [int(k) for k in chosen], float(value[chosen].sum())
                trace.offer(plan(best_sel), best_val)
        lb = max(best_val, trace.best_value)
        keep = np.flatnonzero(rc >= lb - lp_bound - tol)
    # 3. keep only columns that can be in a plan at least as good as the incumbent
    keep = np.union1d(keep, np.asarray(best_sel, dtype=np.int64))
    extra["kept_columns"] = int(len(keep))
    if lp_bound <= lb + max(p.mip_abs_gap, p.mip_rel_gap * abs(lb)):
        # the LP closes the gap tolerance; a proof only when it meets the incumbent (tolerances.proven)
        bound = max(lb, min(lp_bound, float(instance.reward.sum())))
        optimal = proven(bound, trace.best_value)
        return trace.result(
            optimal=optimal,
            bound=bound,
            info={"status": "Optimal" if optimal else hi.GAP_LIMIT, "mip_gap": gap(bound, lb), "nodes": 0, **extra},
        )
    if budget.expired():
        bound = max(min(lp_bound, float(instance.reward.sum())), trace.best_value)
        return trace.result(optimal=False, bound=bound, info={"status": "Time limit reached", "nodes": 0, **extra})
    h = packing_model(p, seed, value[keep], member[keep], klass[keep], limit, integer=True)
    start = np.isin(keep, best_sel).astype(float)
    status, info, values = hi.run(h, budget, start, p)
    if status is None:
        bound = max(min(lp_bound, float(instance.reward.sum())), trace.best_value)
        return trace.result(optimal=False, bound=bound, info={"status": hi.ABANDONED, "nodes": 0, **extra})
    routes = None if values is None else plan(keep[np.flatnonzero(values > 0.5)])
    if routes is not None:
        trace.offer(routes)
    # removed columns only appear in plans worse than lb, so the bound is over kept ones
    bound = float(info.mip_dual_bound)
    bound = min(lp_bound, max(bound, lb)) if math.isfinite(bound) else lp_bound
    bound = max(min(bound, float(instance.reward.sum())), trace.best_value)
    optimal, said = hi.verdict(h, status, bound, trace)
    return trace.result(
        optimal=optimal,
        bound=bound,
        info={"status": said, "mip_gap": float(info.mip_gap), "nodes": int(info.mip_node_count), **extra},
    )


def _as_columns(routes, classes, masks, klass) -> list[int] | None:
    """The column of each non-empty route (same task set, same robot class), or None
    when one of them is not a column (e.g. a subset dropped as dominated)."""
    of_robot = {i: q for q, cls in enumerate(classes) for i in cls}
    sel = []
    for i, r in enumerate(routes):
        if not r:
            continue
        mk = sum(1 << int(j) for j in r)
        hit = np.flatnonzero((masks == mk) & (klass == of_robot[i]))
        if len(hit) == 0:
            return None
        sel.append(int(hit[0]))
    return sel


def _greedy(order, masks, klass, value, limit) -> tuple[list[int], float]:
    used, left, sel, total = 0, limit.copy(), [], 0.0
    for k in order:
        if value[k] <= 0:
            continue
        mk = int(masks[k])
        if mk & used or left[klass[k]] < 1:
            continue
        used |= mk
        left[klass[k]] -= 1
        sel.append(int(k))
        total += float(value[k])
    return sel, total


def packing_model(p, seed, value, member, klass, limit, *, integer: bool) -> highspy.Highs:
    """Set packing: each task in at most one column, at most |class| columns per class."""
    n = member.shape[1]
    h = hi.highs(p, seed)
    # HiGHS presolve and MIP heuristics crawl on tens of thousands of set-packing columns,
    # while the model has only n + classes rows: neither is needed
    h.setOptionValue("presolve", "off")
    nrow = n + len(limit)
    empty_i, empty_f = np.array([], dtype=np.int32), np.array([], dtype=float)
    h.addRows(
        nrow,
        np.full(nrow, -highspy.kHighsInf),
        np.concatenate([np.ones(n), limit]),
        0,
        np.zeros(nrow, dtype=np.int32),
        empty_i,
        empty_f,
    )
    cols, tasks = np.nonzero(member)
    c_all = np.concatenate([cols, np.arange(len(value))])
    r_all = np.concatenate([tasks, n + klass])
    order = np.argsort(c_all, kind="stable")
    c_all, r_all = c_all[order], r_all[order]
    starts = np.searchsorted(c_all, np.arange(len(value))).astype(np.int32)
    upper = np.ones(len(value)) if integer else np.full(len(value), highspy.kHighsInf)
    h.addCols(
        len(value),
        value.astype(float),
        np.zeros(len(value)),
        upper,
        len(r_all),
        starts,
        r_all.astype(np.int32),
        np.ones(len(r_all)),
    )
    if integer:
        idx = np.arange(len(value), dtype=np.int32)
        h.changeColsIntegrality(len(idx), idx, np.array([highspy.HighsVarType.kInteger] * len(idx)))
    h.changeObjectiveSense(highspy.ObjSense.kMaximize)
    return h
